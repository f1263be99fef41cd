"""Independent truth for the circuit integrator: the circuit's laws written
again in plain Python from the written specification (not from the kernel)
and integrated by scipy Radau (tight tolerances) as an event-driven hybrid
system.

Laws, all in SI (gauge pressures, tank at 0):

* smoothed orifice Q = CdA sqrt(2/rho) dp / (dp^2 + dp_cr^2)^(1/4) for the
  valves 1a/1b and both PFCV ports (port area min(pi d2 lift, seat annulus,
  tank drilling), zero when seated); relief Q = G max(0, p - p_set);
* node pressure dp/dt = K_eff(p) / V (sum of inflows - dV/dt);
* effect catalog: piston leak C_il (p_C - p_R) from C to R; pump leak
  C_pl (p_A - p_B) from A to B; entrained air (isothermal, x0 at atmospheric
  pressure) in K_eff(p) at every node; seal friction F_c tanh(v / 1 mm/s)
  + b_c v against the piston motion; motor lag dn/dt = (n_cmd - n) / tau_m
  (the speed limit clips the command);
* PFCV poppet m y'' + B_f y' = (p_B - p_A) A_p - friction, zero-band
  Karnopp, inelastic seats;
* joint: the pendulum bench (``mode="bench"``) or prescribed motion
  (``mode="prescribed"``: theta(t), omega(t) given as functions, as when
  MuJoCo owns the joint); cylinder force p_C A_c - p_R A_r - friction + end
  stops, torque F dx/dtheta.

The non-smooth parts are modes with events, not smoothing:

* poppet stuck / moving with direction s (Karnopp zero band): a moving poppet
  stops when s*yd crosses zero, or on a seat (inelastic); a stuck one starts
  when (p_B - p_A) A_p crosses +-fs0 in a direction it can move;
* each node free / on the pressure floor: a free node lands on the floor when
  p crosses it downwards; a node on the floor leaves when its net inflow
  turns positive.

State order (that of the kernel's state vector, so runs compare column by
column): p_A, p_B, p_C, p_R, y, yd, n, theta, omega.  With ``quadratures``
the run also integrates every flow of the circuit (``QUAD_NAMES``, m^3) as
extra Radau states, for mass-balance checks that do not use the kernel's own
book-keeping.

Only the four-bar kinematics are shared with the package (they have their own
tests against closed-form values and finite differences).
"""

from __future__ import annotations

import bisect
import hashlib
import math
import os
import pickle
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from hydrobiped.hydraulics.linkage import geometry_array, kinematics

P_ATM = 0.1013e6          # Pa, for the entrained-air law
V_FRICTION = 1e-3         # m/s, the tanh width of the seal friction
NS = 9                    # circuit states
QUAD_NAMES = ("pump", "pump_leak", "relief_a", "relief_b", "pfcv_a", "pfcv_b",
              "valve_1a", "valve_1b", "vrv1", "vrv2", "internal_leak",
              "pdv_c", "pdv_r", "cav_a", "cav_b", "cav_c", "cav_r")
# pdv_*: integral of p/K dV (the compression term of a moving chamber);
# cav_*: volume created while a node is held on the pressure floor.


def orifice(cda, dp, rho, dpcr):
    return cda * math.sqrt(2.0 / rho) * dp / (dp * dp + dpcr * dpcr) ** 0.25


def relief(p, pset, g):
    return g * max(0.0, p - pset)


def clip01(u):
    return min(1.0, max(0.0, u))


def piecewise_linear(ts, vs):
    """The linear interpolant of samples (ts, vs), held constant outside:
    how the kernel sees sampled commands."""
    ts = [float(x) for x in ts]
    vs = [float(x) for x in vs]
    last = len(ts) - 2

    def f(t):
        k = min(max(bisect.bisect_right(ts, t) - 1, 0), last)
        s = (t - ts[k]) / (ts[k + 1] - ts[k])
        return vs[k] + (vs[k + 1] - vs[k]) * min(1.0, max(0.0, s))
    return f


def deviation(z_kernel, ref, stroke):
    """Kernel-vs-reference deviations: pressure RMS and max per node over the
    reference's peak pressure, poppet max over the stroke, joint max (deg)."""
    d = np.asarray(z_kernel)[:, :4] - ref.z[:, :4]
    peak = np.abs(ref.z[:, :4]).max()
    return dict(peak=peak,
                p_rms=np.sqrt(np.mean(d ** 2, axis=0)) / peak,
                p_max=np.abs(d).max(axis=0) / peak,
                y=np.abs(np.asarray(z_kernel)[:, 4] - ref.z[:, 4]).max() / stroke,
                theta_deg=np.degrees(np.abs(np.asarray(z_kernel)[:, 7] - ref.z[:, 7]).max()),
                n=np.abs(np.asarray(z_kernel)[:, 6] - ref.z[:, 6]).max())


@dataclass
class RefRun:
    """A reference run sampled at ``t``: ``z`` rows in kernel state order,
    ``force`` the cylinder force (N), ``quad`` the flow integrals (m^3, one
    column per ``QUAD_NAMES``; None without quadratures)."""
    t: np.ndarray
    z: np.ndarray
    force: np.ndarray
    n_events: int
    events: list
    quad: np.ndarray | None

    def q(self, name):
        return self.quad[:, QUAD_NAMES.index(name)]


class HybridReference:
    """``HybridReference(model, n_of_t, ua_of_t, ub_of_t, mode="bench",
    theta_of_t=None, omega_of_t=None)``; ``run(t_eval, s0)`` -> :class:`RefRun`."""

    def __init__(self, model, n_of_t, ua_of_t, ub_of_t, mode="bench",
                 theta_of_t=None, omega_of_t=None):
        if mode not in ("bench", "prescribed"):
            raise ValueError(mode)
        if mode == "prescribed" and (theta_of_t is None or omega_of_t is None):
            raise ValueError("prescribed mode needs theta_of_t and omega_of_t")
        self.m = model
        self.n = n_of_t
        self.ua = ua_of_t
        self.ub = ub_of_t
        self.mode = mode
        self.theta_of_t = theta_of_t
        self.omega_of_t = omega_of_t
        self.g = geometry_array(model.linkage)
        c = model.cylinder
        self.ac = math.pi / 4 * c.bore ** 2
        self.ar = math.pi / 4 * (c.bore ** 2 - c.rod ** 2)
        self.ap = math.pi / 4 * model.pfcv.ball_diameter ** 2
        e = model.effects
        self.c_il, self.c_pl, self.x0 = e.internal_leakage, e.pump_leakage, e.entrained_air
        self.f_c, self.b_c, self.tau_m = (e.cylinder_friction_coulomb,
                                          e.cylinder_friction_viscous, e.motor_lag)
        self.quadratures = False

    # ---------------------------------------------------------------- laws
    def pfcv_cda(self, lift):
        p = self.m.pfcv
        if lift <= 0:
            return 0.0
        area = min(math.pi * p.seat_diameter * lift,
                   math.pi / 4 * (p.seat_diameter ** 2 - p.rod_diameter ** 2),
                   math.pi / 4 * p.tank_passage_diameter ** 2)
        return p.cd * area

    def bulk(self, p):
        """Effective bulk modulus at gauge pressure p (isothermal free air)."""
        K, x0 = self.m.oil.bulk_modulus, self.x0
        if x0 == 0.0:
            return K
        pabs = p + P_ATM
        air = x0 * P_ATM / pabs            # air volume per unit volume at atmosphere
        return ((1.0 - x0) + air) / ((1.0 - x0) / K + air / pabs)

    def speed_command(self, t):
        lim = self.m.pump.speed_limit
        return max(-lim, min(lim, self.n(t)))

    def pump_speed(self, t, s):
        return s[6] if self.tau_m > 0.0 else self.speed_command(t)

    def joint(self, t, s):
        if self.mode == "prescribed":
            return self.theta_of_t(t), self.omega_of_t(t)
        return s[7], s[8]

    def volumes(self, x):
        m = self.m
        return (m.volumes.node_a, m.volumes.node_b,
                m.volumes.cap_hose + m.volumes.cap_dead + self.ac * x,
                m.volumes.rod_hose + m.volumes.rod_dead + self.ar * (m.cylinder.stroke - x))

    def flows(self, t, s):
        m = self.m
        pa, pb, pc, pr, y = s[0], s[1], s[2], s[3], s[4]
        th, om = self.joint(t, s)
        rho, dpcr = m.oil.density, m.valves.dp_critical
        x, dxdth = kinematics(self.g, th)[:2]
        v = dxdth * om
        G, Gv = m.pump_relief.override, m.variable_relief.override
        rv, vrv, cdav = m.pump_relief.set_pressure, m.variable_relief.set_pressure, \
            m.valves.cd_area_max
        q = dict(
            pump=m.pump.displacement * self.pump_speed(t, s) / 60.0,
            pump_leak=self.c_pl * (pa - pb),
            relief_a=relief(pa, rv, G), relief_b=relief(pb, rv, G),
            pfcv_a=orifice(self.pfcv_cda(y), pa, rho, dpcr),
            pfcv_b=orifice(self.pfcv_cda(m.pfcv.stroke - y), pb, rho, dpcr),
            valve_1a=orifice(clip01(self.ua(t)) * cdav, pa - pr, rho, dpcr),
            valve_1b=orifice(clip01(self.ub(t)) * cdav, pb - pc, rho, dpcr),
            vrv1=relief(pc, vrv, Gv), vrv2=relief(pr, vrv, Gv),
            internal_leak=self.c_il * (pc - pr),
        )
        q["net"] = (q["pump"] - q["pump_leak"] - q["relief_a"] - q["pfcv_a"] - q["valve_1a"],
                    -q["pump"] + q["pump_leak"] - q["relief_b"] - q["pfcv_b"] - q["valve_1b"],
                    q["valve_1b"] - q["vrv1"] - q["internal_leak"] - self.ac * v,
                    q["valve_1a"] - q["vrv2"] + q["internal_leak"] + self.ar * v)
        q["x"], q["dxdth"], q["v"], q["th"], q["om"] = x, dxdth, v, th, om
        return q

    def cylinder_force(self, pc, pr, x, v):
        c = self.m.cylinder
        f = pc * self.ac - pr * self.ar
        f -= self.f_c * math.tanh(v / V_FRICTION) + self.b_c * v
        if x < 0:
            f += -c.end_stop_stiffness * x - c.end_stop_damping * v
        elif x > c.stroke:
            f += -c.end_stop_stiffness * (x - c.stroke) - c.end_stop_damping * v
        return f

    def force(self, t, s):
        q = self.flows(t, s)
        return self.cylinder_force(s[2], s[3], q["x"], q["v"])

    def joint_accel(self, s, q):
        ld = self.m.load
        f = self.cylinder_force(s[2], s[3], q["x"], q["v"])
        th, om = q["th"], q["om"]
        tau = f * q["dxdth"] - ld.mass * ld.gravity * ld.arm * math.sin(th) - ld.damping * om
        return tau / (ld.inertia + ld.mass * ld.arm ** 2)

    def poppet_accel(self, s, stuck, sdir):
        if stuck:
            return 0.0, 0.0
        pf = self.m.pfcv
        fp = (s[1] - s[0]) * self.ap
        return s[5], (fp - sdir * pf.friction - pf.viscous * s[5]) / pf.mass

    def rhs(self, t, s, stuck, sdir, floor):
        s = s.tolist()          # Python floats: several times faster than numpy scalars
        q = self.flows(t, s)
        vols = self.volumes(q["x"])
        dp = [0.0 if floor[i] else self.bulk(s[i]) / vols[i] * q["net"][i] for i in range(4)]
        ydot, ydd = self.poppet_accel(s, stuck, sdir)
        dn = (self.speed_command(t) - s[6]) / self.tau_m if self.tau_m > 0.0 else 0.0
        if self.mode == "bench":
            dth, dom = s[8], self.joint_accel(s, q)
        else:
            dth = dom = 0.0
        out = [dp[0], dp[1], dp[2], dp[3], ydot, ydd, dn, dth, dom]
        if self.quadratures:
            out += self.quadrature_rates(s, q, floor)
        return np.array(out)

    def quadrature_rates(self, s, q, floor):
        K = self.m.oil.bulk_modulus
        dvc, dvr = self.ac * q["v"], -self.ar * q["v"]
        net = q["net"]
        cav = [-net[i] if floor[i] else 0.0 for i in range(4)]
        return [q[k] for k in QUAD_NAMES[:11]] + [s[2] / K * dvc, s[3] / K * dvr] + cav

    # -------------------------------------------------------------- events
    def start_motion(self, s):
        """(stuck, direction) of a poppet at rest in state s."""
        pf = self.m.pfcv
        fp = (s[1] - s[0]) * self.ap
        if fp > pf.friction and s[4] < pf.stroke:
            return False, 1.0
        if fp < -pf.friction and s[4] > 0:
            return False, -1.0
        return True, 0.0

    def event_functions(self, s, stuck, sdir, floor):
        """(function, kind) pairs of the events that can end the current mode."""
        lx, fs0, ap, floor_p = self.m.pfcv.stroke, self.m.pfcv.friction, self.ap, \
            self.m.oil.pressure_floor
        ev = []

        def add(fn, direction, kind):
            fn.terminal, fn.direction = True, direction
            ev.append((fn, kind))

        if stuck:
            if s[4] < lx:
                add(lambda t, st: (st[1] - st[0]) * ap - fs0, 1, "start+")
            if s[4] > 0:
                add(lambda t, st: (st[1] - st[0]) * ap + fs0, -1, "start-")
        else:
            add(lambda t, st, sd=sdir: sd * st[5], -1, "stop")
            add(lambda t, st: st[4], -1, "seat0")
            add(lambda t, st: st[4] - lx, 1, "seatL")
        for i in range(4):
            if floor[i]:
                add(lambda t, st, i=i: self.flows(t, st)["net"][i], 1, f"leave{i}")
            else:
                add(lambda t, st, i=i: st[i] - floor_p, -1, f"land{i}")
        return ev

    def apply_event(self, kind, s, floor):
        """New (stuck, sdir) after event ``kind``; edits s and floor in place."""
        lx = self.m.pfcv.stroke
        if kind in ("stop", "seat0", "seatL"):
            s[5] = 0.0
            if kind == "seat0":
                s[4] = 0.0
            if kind == "seatL":
                s[4] = lx
            return self.start_motion(s)
        if kind.startswith("start"):
            return False, (1.0 if kind == "start+" else -1.0)
        if kind.startswith("land"):
            s[int(kind[-1])] = self.m.oil.pressure_floor
            floor[int(kind[-1])] = True
        elif kind.startswith("leave"):
            floor[int(kind[-1])] = False
        return None

    # -------------------------------------------------------------- driver
    def default_atol(self):
        return np.array([1e-3] * 4 + [1e-13, 1e-11, 1e-7, 1e-11, 1e-10])

    def run(self, t_eval, s0, rtol=1e-9, atol=None, max_step=2e-3, quadratures=False):
        """Integrate from ``s0`` (kernel state order) over ``t_eval``.

        With the environment variable ``HYDROBIPED_REFERENCE_CACHE`` naming a
        folder, runs are memoised there (keyed by the model, the inputs
        sampled on a fine grid, the initial state and the tolerances); the
        mutation check uses it, the test suite does not."""
        t_eval = np.asarray(t_eval, dtype=float)
        atol = self.default_atol() if atol is None else np.asarray(atol, dtype=float)
        cache = os.environ.get("HYDROBIPED_REFERENCE_CACHE")
        if not cache:
            return self._integrate(t_eval, s0, rtol, atol, max_step, quadratures)
        key = self._cache_key(t_eval, s0, rtol, atol, max_step, quadratures)
        path = Path(cache) / f"ref-{key}.pkl"
        if path.exists():
            return pickle.loads(path.read_bytes())
        out = self._integrate(t_eval, s0, rtol, atol, max_step, quadratures)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_bytes(pickle.dumps(out))
        tmp.replace(path)
        return out

    def _cache_key(self, t_eval, s0, rtol, atol, max_step, quadratures):
        fine = np.linspace(t_eval[0], t_eval[-1], 4 * t_eval.size + 1)
        fns = [self.n, self.ua, self.ub] + ([self.theta_of_t, self.omega_of_t]
                                             if self.mode == "prescribed" else [])
        h = hashlib.sha256()
        h.update(repr((self.m, self.mode, rtol, max_step, quadratures)).encode())
        for a in [t_eval, np.asarray(s0, dtype=float), atol] + \
                [np.array([f(x) for x in fine]) for f in fns]:
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        return h.hexdigest()[:32]

    def _integrate(self, t_eval, s0, rtol, atol, max_step, quadratures):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            # Radau's step-size control divides by a zero error norm on
            # states that do not move (a stuck poppet): harmless
            warnings.simplefilter("ignore", RuntimeWarning)
            return self._integrate_modes(t_eval, s0, rtol, atol, max_step, quadratures)

    def _integrate_modes(self, t_eval, s0, rtol, atol, max_step, quadratures):
        self.quadratures = quadratures
        s = np.array(s0[:NS], dtype=float)
        if self.tau_m == 0.0:
            s[6] = self.speed_command(t_eval[0])
        if quadratures:
            s = np.r_[s, np.zeros(len(QUAD_NAMES))]
            atol = np.r_[atol, np.full(len(QUAD_NAMES), 1e-16)]
        floor = [bool(s[i] <= self.m.oil.pressure_floor) for i in range(4)]
        stuck, sdir = (True, 0.0) if s[5] == 0.0 else (False, math.copysign(1.0, s[5]))
        if stuck:
            stuck, sdir = self.start_motion(s)
        t0, t_end = float(t_eval[0]), float(t_eval[-1])
        ts, ys, events = [], [], []
        while t0 < t_end:
            ev = self.event_functions(s, stuck, sdir, floor)
            fl = list(floor)
            sol = solve_ivp(lambda t, st: self.rhs(t, st, stuck, sdir, fl), (t0, t_end), s,
                            method="Radau", rtol=rtol, atol=atol, events=[e for e, _ in ev],
                            dense_output=True, max_step=max_step)
            if sol.status < 0:
                raise RuntimeError(sol.message)
            t_stop = sol.t[-1]
            sel = t_eval[(t_eval >= t0) & (t_eval <= t_stop)]
            if ts and sel.size:
                sel = sel[sel > ts[-1][-1]]
            if sel.size:
                ts.append(sel)
                ys.append(sol.sol(sel).T)
            s = sol.y[:, -1].copy()
            if sol.status == 1:
                for (_, kind), te in zip(ev, sol.t_events):
                    if len(te):
                        events.append((float(te[0]), kind))
                        new = self.apply_event(kind, s, floor)
                        if new is not None:
                            stuck, sdir = new
                if len(events) > 200000:
                    raise RuntimeError("too many events")
            t0 = t_stop
        return self.result(np.concatenate(ts), np.vstack(ys), events)

    def result(self, t, y, events):
        z = y[:, :NS].copy()
        for k, tk in enumerate(t):
            if self.tau_m == 0.0:
                z[k, 6] = self.speed_command(tk)
            if self.mode == "prescribed":
                z[k, 7], z[k, 8] = self.theta_of_t(tk), self.omega_of_t(tk)
        force = np.array([self.force(tk, zk) for tk, zk in zip(t, z)])
        quad = y[:, NS:].copy() if self.quadratures else None
        return RefRun(t, z, force, len(events), events, quad)


# ------------------------------------------------------------ test inputs
def sweep_speed(T, n0=500.0, n1=2000.0, f0=0.5, f1=1.5):
    """Pump speed (rpm) of a sine whose amplitude rises n0 -> n1 and frequency
    f0 -> f1 Hz over T seconds (a valves-closed drive that reaches the relief
    valves and the pressure floor and switches the poppet)."""
    def n(t):
        return (n0 + (n1 - n0) * t / T) * math.sin(
            2 * math.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / T))
    return n


def two_tone_speed(t):
    """Pump speed (rpm) of the open-loop bench drive: 400 rpm at 0.5 Hz plus
    150 rpm at 1.3 Hz."""
    return 400 * math.sin(2 * math.pi * 0.5 * t) + 150 * math.sin(2 * math.pi * 1.3 * t)


def sampled_inputs(t, n_of_t, ua, ub):
    """Kernel input rows (n_cmd, valve 1a, valve 1b) at the sample times ``t``."""
    u = np.empty((len(t), 3))
    u[:, 0] = [n_of_t(x) for x in t]
    u[:, 1], u[:, 2] = ua, ub
    return u


def reference_for(model, t, u, **kw):
    """A bench-mode reference that sees exactly the kernel's inputs (the
    linear interpolant of the sampled rows ``u``)."""
    return HybridReference(model, piecewise_linear(t, u[:, 0]), piecewise_linear(t, u[:, 1]),
                           piecewise_linear(t, u[:, 2]), **kw)

