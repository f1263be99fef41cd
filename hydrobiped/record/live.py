"""Live simulations for MuJoCo's interactive viewer (``hydrobiped view``).

* the bench: the reference bench's pendulum load built as a MuJoCo model
  (:func:`bench_pendulum_xml`, the circuit file's ``[load]``: mass at the arm,
  I0 besides M l^2, joint damping) with its hydraulic joint attached through
  :func:`hydrobiped.attach` and the bench controller gains, driven by a bench
  case's demand;
* the walk: :func:`hydrobiped.robot.walk.run_walk` as it is, watched through a
  chained ``mjcb_control`` hook that syncs the viewer (installed once the
  walk's model is compiled).

Both run in simulation time paced to the wall clock (:class:`Pacer`); closing
the viewer ends the run.  The viewer is passed in (``launch``: a function of
(m, d) returning a ``mujoco.viewer.Handle``-like object), so this module opens
no window itself and can be run headless in tests.
"""

from __future__ import annotations

import time

import mujoco

from hydrobiped.params import Model

__all__ = ["bench_pendulum_xml", "Pacer", "frame", "close_viewer", "run_bench", "run_walk_live"]

SYNC_HZ = 60.0


def bench_pendulum_xml(model: Model) -> str:
    """MJCF of the bench's pendulum: hinge 'hip' (linkage angle, 0 hanging),
    motor 'hip_motor', the load mass at the arm below the pivot."""
    ld = model.load
    i0 = max(ld.inertia, 1e-6)
    return f"""<mujoco model="reference_bench">
  <option timestep="{model.integration.control_period}" integrator="implicitfast"
          gravity="0 0 {-ld.gravity}"/>
  <visual><global azimuth="90" elevation="-10"/></visual>
  <worldbody>
    <light pos="0 -2 2" dir="0 1 -1"/>
    <geom type="box" size="0.05 0.05 0.05" pos="0 0.1 0" rgba="0.3 0.3 0.3 1"/>
    <body name="arm">
      <joint name="hip" type="hinge" axis="0 1 0" damping="{ld.damping}"/>
      <geom type="capsule" fromto="0 0 0 0 0 {-ld.arm}" size="0.01" mass="0"/>
      <geom type="sphere" size="0.04" pos="0 0 {-ld.arm}" rgba="0.8 0.4 0.2 1" mass="0"/>
      <inertial pos="0 0 {-ld.arm}" mass="{max(ld.mass, 1e-6)}" diaginertia="{i0} {i0} {i0}"/>
    </body>
  </worldbody>
  <actuator><motor name="hip_motor" joint="hip" gear="1"/></actuator>
</mujoco>"""


class Pacer:
    """Keeps simulation time at wall-clock pace and syncs the viewer every
    1/60 s of simulation time (60 Hz once paced)."""

    def __init__(self, viewer):
        self.viewer = viewer
        self.wall0 = None
        self.t0 = 0.0
        self.next_sync = 0.0

    def __call__(self, t: float) -> bool:
        """After a step at sim time ``t``; False once the viewer is closed."""
        now = time.perf_counter()
        if self.wall0 is None:
            self.wall0, self.t0 = now, t
        ahead = (t - self.t0) - (now - self.wall0)
        if ahead > 0.0:
            time.sleep(ahead)
        if t >= self.next_sync:
            self.next_sync = t + 1.0 / SYNC_HZ
            if not self.viewer.is_running():
                return False
            self.viewer.sync()
        return True


def frame(viewer, body: int, distance: float, elevation: float = -15.0,
          azimuth: float = 135.0) -> None:
    """Point the viewer's camera at ``body`` and follow it (a stand-in viewer
    without a camera is left alone)."""
    cam = getattr(viewer, "cam", None)
    if cam is None:
        return
    with viewer.lock():
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = body
        cam.distance, cam.elevation, cam.azimuth = distance, elevation, azimuth


def close_viewer(viewer, settle: float = 0.5) -> None:
    """Close a passive viewer with a pause before and after: MuJoCo 4.0.1's
    passive viewer closed right after a sync crashed (SIGSEGV) or hung in 3 of
    10 runs on Xvfb + Mesa; with the pauses, 12 of 12 closed cleanly."""
    time.sleep(settle)
    viewer.close()
    time.sleep(settle)


def run_bench(case: str, controller: str, launch, seconds: float | None = None):
    """A bench case live; returns the attachment (its log) when the viewer closes
    or after ``seconds`` (default: the case's duration, then it repeats)."""
    from hydrobiped.joints.attach import HydraulicJoint, attach
    from hydrobiped.control.experiments import CASES
    from hydrobiped.params import default_model_path, load_model
    c = CASES[case]
    model = load_model(default_model_path())
    m = mujoco.MjModel.from_xml_string(bench_pendulum_xml(model))
    d = mujoco.MjData(m)
    d.qpos[0] = c.demand(0.0)[0]
    joint = HydraulicJoint(circuit=model, controller=controller, gains="controller")
    end = seconds if seconds is not None else float("inf")
    with attach(m, {"hip": joint}) as hyd:
        viewer = launch(m, d)
        try:
            hyd.demand["hip"] = lambda t: c.demand(t % c.duration)
            frame(viewer, 0, 4.0 * model.load.arm, elevation=-5.0, azimuth=90.0)
            pace = Pacer(viewer)
            while d.time < end and pace(d.time):
                mujoco.mj_step(m, d)
        finally:
            close_viewer(viewer)
    return hyd


class _Watched:
    """The walk's hip actuator, unchanged, that installs the viewer hook at its
    first call (the walk's model is compiled by then: MuJoCo's Python bindings
    refuse to compile a model while a Python control callback is installed)."""

    def __init__(self, hip, install):
        self.hip, self._install = hip, install

    def reset(self) -> None:
        self.hip.reset()

    def torque(self, *args, **kw):
        if self._install is not None:
            self._install()
            self._install = None
        return self.hip.torque(*args, **kw)

    def __getattr__(self, name):
        return getattr(self.hip, name)


def run_walk_live(launch, hip_actuator, **walk_kw):
    """:func:`hydrobiped.robot.walk.run_walk` with a viewer on its MuJoCo model.

    A chained ``mjcb_control`` hook (the previous callback keeps running),
    installed once the walk's model exists, opens the viewer at the first
    step, paces and syncs it; closing the viewer interrupts the walk (which
    returns what ran)."""
    from hydrobiped.robot import walk as wk
    state = {"viewer": None, "pace": None}
    previous = mujoco.get_mjcb_control()

    def hook(m, d):
        if previous is not None:
            previous(m, d)
        if state["pace"] is None:
            if state["viewer"] is not None:       # launch_passive's own mj_forward
                return
            state["viewer"] = "opening"
            state["viewer"] = launch(m, d)
            frame(state["viewer"], 1, 3.0)         # body 1: the floating base (pelvis)
            state["pace"] = Pacer(state["viewer"])
        if not state["pace"](d.time):
            raise KeyboardInterrupt

    try:
        return wk.run_walk(hip_actuator=_Watched(hip_actuator,
                                                 lambda: mujoco.set_mjcb_control(hook)),
                           **walk_kw)
    finally:
        mujoco.set_mjcb_control(previous)
        if state["pace"] is not None:
            close_viewer(state["viewer"])
