"""Independent truth for the circuit integrator: the same SPEC laws written
again in plain numpy and integrated by scipy Radau (tight tolerances) as an
event-driven hybrid system.

The non-smooth parts are modes with events, not smoothing:

* poppet stuck / moving with direction s (Karnopp zero band): a moving poppet
  stops when s*yd crosses zero, or on a seat (inelastic); a stuck one starts
  when (p_B - p_A) A_p crosses +-fs0 in a direction it can move;
* each node free / on the pressure floor: a free node lands on the floor when
  p crosses it downwards; a node on the floor leaves when its net inflow
  turns positive.

Only the four-bar kinematics are shared with the package (they have their own
tests against closed-form values and finite differences).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from hydrobiped.linkage import geometry_array, kinematics


def orifice(cda, dp, rho, dpcr):
    return cda * math.sqrt(2.0 / rho) * dp / (dp * dp + dpcr * dpcr) ** 0.25


def relief(p, pset, g):
    return g * max(0.0, p - pset)


class HybridReference:
    def __init__(self, model, n_of_t, ua_of_t, ub_of_t, mode="bench"):
        self.m = model
        self.n = n_of_t
        self.ua = ua_of_t
        self.ub = ub_of_t
        self.mode = mode
        self.g = geometry_array(model.linkage)
        c = model.cylinder
        self.ac = math.pi / 4 * c.bore ** 2
        self.ar = math.pi / 4 * (c.bore ** 2 - c.rod ** 2)

    # ---------------------------------------------------------------- laws
    def pfcv_cda(self, lift):
        p = self.m.pfcv
        if lift <= 0:
            return 0.0
        area = min(math.pi * p.seat_diameter * lift,
                   math.pi / 4 * (p.seat_diameter ** 2 - p.rod_diameter ** 2),
                   math.pi / 4 * p.tank_passage_diameter ** 2)
        return p.cd * area

    def flows(self, t, s):
        m = self.m
        pa, pb, pc, pr, y, yd, th, om = s
        rho, dpcr = m.oil.density, m.valves.dp_critical
        x, dxdth = kinematics(self.g, th)[:2]
        v = dxdth * om
        n = max(-m.pump.speed_limit, min(m.pump.speed_limit, self.n(t)))
        qp = m.pump.displacement * n / 60.0
        lx = m.pfcv.stroke
        G, Gv = m.pump_relief.override, m.variable_relief.override
        q = dict(
            qp=qp,
            rva=relief(pa, m.pump_relief.set_pressure, G),
            rvb=relief(pb, m.pump_relief.set_pressure, G),
            ta=orifice(self.pfcv_cda(y), pa, rho, dpcr),
            tb=orifice(self.pfcv_cda(lx - y), pb, rho, dpcr),
            v1a=orifice(min(1, max(0, self.ua(t))) * m.valves.cd_area_max, pa - pr, rho, dpcr),
            v1b=orifice(min(1, max(0, self.ub(t))) * m.valves.cd_area_max, pb - pc, rho, dpcr),
            vrv1=relief(pc, m.variable_relief.set_pressure, Gv),
            vrv2=relief(pr, m.variable_relief.set_pressure, Gv),
        )
        q["inA"] = q["qp"] - q["rva"] - q["ta"] - q["v1a"]
        q["inB"] = -q["qp"] - q["rvb"] - q["tb"] - q["v1b"]
        q["inC"] = q["v1b"] - q["vrv1"] - self.ac * v
        q["inR"] = q["v1a"] - q["vrv2"] + self.ar * v
        q["x"], q["dxdth"], q["v"] = x, dxdth, v
        return q

    def rhs(self, t, s, stuck, sdir, floor):
        m = self.m
        q = self.flows(t, s)
        pa, pb, pc, pr, y, yd, th, om = s
        K = m.oil.bulk_modulus
        x = q["x"]
        vols = (m.volumes.node_a, m.volumes.node_b,
                m.volumes.cap_hose + m.volumes.cap_dead + self.ac * x,
                m.volumes.rod_hose + m.volumes.rod_dead + self.ar * (m.cylinder.stroke - x))
        dp = [K / V * qin for V, qin in zip(vols, (q["inA"], q["inB"], q["inC"], q["inR"]))]
        for i in range(4):
            if floor[i]:
                dp[i] = 0.0
        # poppet
        if stuck:
            ydd = 0.0
            ydot = 0.0
        else:
            fp = (pb - pa) * m.pfcv.ball_area
            ydd = (fp - sdir * m.pfcv.friction - m.pfcv.viscous * yd) / m.pfcv.mass
            ydot = yd
        # joint
        if self.mode == "bench":
            c = m.cylinder
            f = pc * self.ac - pr * self.ar
            if x < 0:
                f += -c.end_stop_stiffness * x - c.end_stop_damping * q["v"]
            elif x > c.stroke:
                f += -c.end_stop_stiffness * (x - c.stroke) - c.end_stop_damping * q["v"]
            ld = m.load
            tau = f * q["dxdth"] - ld.mass * ld.gravity * ld.arm * math.sin(th) - ld.damping * om
            dom = tau / (ld.inertia + ld.mass * ld.arm ** 2)
        else:
            dom = 0.0
        return np.array([dp[0], dp[1], dp[2], dp[3], ydot, ydd, om, dom])

    # -------------------------------------------------------------- driver
    def run(self, t_eval, s0, rtol=1e-9, atol=None, max_step=2e-3):
        m = self.m
        lx, fs0, ap = m.pfcv.stroke, m.pfcv.friction, m.pfcv.ball_area
        floor_p = m.oil.pressure_floor
        if atol is None:
            atol = np.array([1e-3] * 4 + [1e-13, 1e-11, 1e-11, 1e-10])
        s = np.array(s0, dtype=float)
        stuck = s[5] == 0.0
        sdir = 0.0 if stuck else math.copysign(1.0, s[5])
        floor = [bool(s[i] <= floor_p) for i in range(4)]
        t0, t_end = float(t_eval[0]), float(t_eval[-1])
        ts, ys = [], []
        n_events = 0

        def start_motion(state):
            fp = (state[1] - state[0]) * ap
            if fp > fs0 and state[4] < lx:
                return False, 1.0
            if fp < -fs0 and state[4] > 0:
                return False, -1.0
            return True, 0.0

        if stuck:
            stuck, sdir = start_motion(s)
        while t0 < t_end:
            events = []
            kinds = []
            if stuck:
                if s[4] < lx:
                    e = (lambda t, st: (st[1] - st[0]) * ap - fs0)
                    e.terminal, e.direction = True, 1
                    events.append(e); kinds.append("start+")
                if s[4] > 0:
                    e = (lambda t, st: (st[1] - st[0]) * ap + fs0)
                    e.terminal, e.direction = True, -1
                    events.append(e); kinds.append("start-")
            else:
                sd = sdir
                e = (lambda t, st, sd=sd: sd * st[5])
                e.terminal, e.direction = True, -1
                events.append(e); kinds.append("stop")
                e = (lambda t, st: st[4])
                e.terminal, e.direction = True, -1
                events.append(e); kinds.append("seat0")
                e = (lambda t, st: st[4] - lx)
                e.terminal, e.direction = True, 1
                events.append(e); kinds.append("seatL")
            for i in range(4):
                if floor[i]:
                    key = ("inA", "inB", "inC", "inR")[i]
                    e = (lambda t, st, key=key: self.flows(t, st)[key])
                    e.terminal, e.direction = True, 1
                    events.append(e); kinds.append(f"leave{i}")
                else:
                    e = (lambda t, st, i=i: st[i] - floor_p)
                    e.terminal, e.direction = True, -1
                    events.append(e); kinds.append(f"land{i}")
            mask = (t_eval >= t0) & (t_eval <= t_end)
            fl = list(floor)
            sol = solve_ivp(lambda t, st: self.rhs(t, st, stuck, sdir, fl), (t0, t_end), s,
                            method="Radau", rtol=rtol, atol=atol, events=events,
                            dense_output=True, max_step=max_step)
            if sol.status < 0:
                raise RuntimeError(sol.message)
            t_stop = sol.t[-1]
            sel = t_eval[mask & (t_eval <= t_stop)]
            if ts and sel.size and sel[0] <= ts[-1][-1]:
                sel = sel[sel > ts[-1][-1]]
            if sel.size:
                ts.append(sel)
                ys.append(sol.sol(sel).T)
            s = sol.y[:, -1].copy()
            if sol.status == 1:
                n_events += 1
                fired = [k for k, te in zip(kinds, sol.t_events) if len(te)]
                for k in fired:
                    if k in ("stop", "seat0", "seatL"):
                        s[5] = 0.0
                        if k == "seat0":
                            s[4] = 0.0
                        if k == "seatL":
                            s[4] = lx
                        stuck, sdir = start_motion(s)
                    elif k.startswith("start"):
                        stuck, sdir = False, (1.0 if k == "start+" else -1.0)
                    elif k.startswith("land"):
                        i = int(k[-1])
                        s[i] = floor_p
                        floor[i] = True
                    elif k.startswith("leave"):
                        floor[int(k[-1])] = False
                if n_events > 200000:
                    raise RuntimeError("too many events")
            t0 = t_stop
        return np.concatenate(ts), np.vstack(ys), n_events
