"""The viewer layout (Rerun blueprint) a recording opens with."""

from __future__ import annotations

from typing import Iterable

from hydrobiped.record.format import E_META_INFO, E_META_OVERVIEW, E_WORLD, TIMELINE, joint_entity


WALK_EYE = (2.0, -1.6, 1.1)
WALK_LOOK = (0.0, 0.0, 0.75)


def _hydraulic_tab(j: str):
    e = joint_entity(j)
    return _rrb().Vertical(
        _ts(f"{e}/angle", f"{j}: joint angle (deg)"),
        _ts(f"{e}/error", f"{j}: joint error (deg)"),
        _ts(f"{e}/torque", f"{j}: joint torque (N m)"),
        _ts(f"{e}/cylinder/force", f"{j}: cylinder force (N)"),
        _ts(f"{e}/pressure", f"{j}: pressures (MPa)"),
        _ts(f"{e}/poppet", f"{j}: poppet y (mm)"),
        _ts(e, f"{j}: mode (1 = pressure), valves", [f"{e}/mode", f"{e}/valves"]),
        _ts(f"{e}/pump", f"{j}: pump speed (rpm)"),
        _ts(f"{e}/cylinder/x", f"{j}: cylinder x (mm)"),
        name=str(j))


_SHORT = (("left_", "L "), ("right_", "R "), ("_yaw", " Y"), ("_roll", " R"),
          ("_pitch", " P"), ("_", " "))


def _short(joint: str) -> str:
    """Plot title of a joint, short enough for a small plot:
    "left_ankle_pitch" -> "L ankle P" (Y, R, P: yaw, roll, pitch)."""
    for a, b in _SHORT:
        joint = joint.replace(a, b)
    return joint


def _other_joints_tab(names):
    """Compact panel: one small plot per joint, angles (demand grey, actual
    blue) above, torques (orange) below; no legends (fixed colours)."""
    rrb = _rrb()
    cols = 4
    angles = rrb.Grid(*[_ts(joint_entity(j, "angle"), f"{_short(j)} °", legend=False)
                        for j in names], grid_columns=cols, name="angles (deg)")
    torques = rrb.Grid(*[_ts(joint_entity(j, "torque"), f"{_short(j)} Nm", legend=False)
                         for j in names], grid_columns=cols, name="torques (N m)")
    return rrb.Vertical(angles, torques, name="other joints")


def _rrb():
    import rerun.blueprint as rrb
    return rrb


def _ts(origin: str, name: str, contents=None, legend: bool = True):
    rrb = _rrb()
    kw = {} if legend else {"plot_legend": rrb.PlotLegend(visible=False)}
    if contents is None:
        return rrb.TimeSeriesView(origin=origin, name=name, **kw)
    return rrb.TimeSeriesView(origin=origin, contents=contents, name=name, **kw)


def _view3d(kind: str, track: str | None):
    rrb = _rrb()
    if kind != "walk" or not track:
        return rrb.Spatial3DView(origin=E_WORLD, name="robot" if kind == "walk" else "bench")
    eye = rrb.EyeControls3D(kind=rrb.components.Eye3DKind.Orbital, position=WALK_EYE,
                            look_target=WALK_LOOK, eye_up=(0.0, 0.0, 1.0),
                            tracking_entity=track)
    return rrb.Spatial3DView(origin=E_WORLD, name="robot (follows the pelvis)",
                             eye_controls=eye)


def make_blueprint(kind: str, joint_names: Iterable[str], other_joints: Iterable[str] = (),
                   track: str | None = None):
    """Default layout: 3D view (walks: the eye frames the robot and follows
    ``track``, the pelvis entity) + run page left; right one tab per
    hydraulic joint (angle, error, torque, cylinder force, pressures, poppet,
    mode & valves, pump, cylinder x) and one compact tab for the other
    joints (angle and torque of each)."""
    rrb = _rrb()
    tabs = [_hydraulic_tab(j) for j in joint_names]
    other = list(other_joints)
    if other:
        tabs.append(_other_joints_tab(other))
    left = rrb.Vertical(_view3d(kind, track),
                        rrb.TextDocumentView(origin=E_META_OVERVIEW, name="run"),
                        row_shares=[3, 1])
    right = rrb.Tabs(*tabs) if tabs else rrb.TextDocumentView(origin=E_META_INFO)
    panels = [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed")]
    if kind == "walk":      # a walk plays on open, in a loop, the eye following it
        panels.append(rrb.TimePanel(state="collapsed", timeline=TIMELINE,
                                    play_state="playing", loop_mode="all"))
    else:
        panels.append(rrb.TimePanel(state="collapsed"))
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[1, 1]), *panels)
