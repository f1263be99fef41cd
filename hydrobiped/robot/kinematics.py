"""Compiled whole-body kinematics and the limit-aware IK solve of
:mod:`hydrobiped.robot.ik`.

The robot is a tree of a free-flyer root and revolute joints (Pinocchio's
model of ``models/wabian.xml``; :func:`tree_of` refuses any other joint
type).  :func:`tree_of` copies what the kinematics needs out of the
Pinocchio model into flat arrays (parents, joint placements, axes, body
masses and centres of mass, the two sole frames), and the numba kernels
below compute from them, per IK iteration:

* forward kinematics: every joint's world placement
  ``oMi[j] = oMi[parent] * placement[j] * exp(axis[j] q_j)``; the root's
  pose from its position and quaternion (Pinocchio's ``x y z w`` order);
* the task errors of ``ik.WholeBodyIK`` (both soles' 6D pose, pelvis
  attitude and height, whole-body CoM x y) and their Jacobian in the
  variables (the root's 6 local velocities, then the 12 leg joints), the
  columns Pinocchio's ``getFrameJacobian(LOCAL_WORLD_ALIGNED)``,
  ``getJointJacobian`` and ``jacobianCenterOfMass`` give (checked against
  Pinocchio and against central differences of the errors in
  ``tests/test_ik_limits.py``);
* the Newton step: damped least squares with the joint box
  ``lo <= q + dq <= hi`` enforced exactly by a primal active-set method
  (:func:`box_dls`), the root's ``q (+) v`` by the SE(3) exponential, as
  ``pinocchio.integrate``.

Working in compiled code, one call per IK pass (all frames), is what makes
the 20-step plan fast (issue 16): the former loop spent about 0.15 ms of
Python and Pinocchio calls per iteration.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
from numba import njit

# joint kinds of the tree arrays
FREE, REVOLUTE = 0, 1

NT = 18          # task rows: left (pos, rot), right (pos, rot), pelvis rot, pelvis z, CoM xy
PELVIS_ROT_ROWS, PELVIS_Z_ROW = slice(12, 15), 15    # of those rows (task(), the weights)
NX = 18          # variables: root (6, local velocity), 12 leg joints


def tree_of(model, sole_frames, var_joints) -> tuple:
    """The arrays of the kernels (a tuple, as numba takes it: parent, kind,
    placement rotation / translation, axis, q index, variable column, mass,
    centre-of-mass lever, the soles' parent joints and placements, and
    ``anc[f, j]``: joint j moves sole f), from a Pinocchio ``model``:
    ``sole_frames`` (left, right frame ids), ``var_joints`` (the joint ids
    of the 12 IK variables after the root, in column order)."""
    nj = model.njoints
    parent = np.zeros(nj, np.int64)
    kind = np.full(nj, -1, np.int64)
    Rpl = np.zeros((nj, 3, 3))
    ppl = np.zeros((nj, 3))
    axis = np.zeros((nj, 3))
    qidx = np.zeros(nj, np.int64)
    mass = np.zeros(nj)
    lever = np.zeros((nj, 3))
    q0 = pin.neutral(model)
    for j in range(1, nj):
        jm = model.joints[j]
        name = jm.shortname()
        if j == 1 and name == "JointModelFreeFlyer":
            kind[j] = FREE
        elif name.startswith("JointModelR") and jm.nq == 1 and jm.nv == 1 \
                and "Unbounded" not in name:
            kind[j] = REVOLUTE
            jd = jm.createData()
            jm.calc(jd, q0)
            S = np.array(jd.S).ravel()
            if np.abs(S[:3]).max() > 0:
                raise ValueError(f"joint {model.names[j]}: not a pure rotation")
            axis[j] = S[3:6]
        else:
            raise ValueError(f"joint {model.names[j]} ({name}): the compiled IK takes a "
                             "free-flyer root and revolute joints only")
        parent[j] = model.parents[j]
        Rpl[j] = model.jointPlacements[j].rotation
        ppl[j] = model.jointPlacements[j].translation
        qidx[j] = model.idx_qs[j]
        mass[j] = model.inertias[j].mass
        lever[j] = model.inertias[j].lever
    col = np.full(nj, -1, np.int64)
    for c, j in enumerate(var_joints):
        col[j] = 6 + c
    fj = np.array([model.frames[f].parentJoint for f in sole_frames], np.int64)
    fR = np.stack([model.frames[f].placement.rotation for f in sole_frames])
    fp = np.stack([model.frames[f].placement.translation for f in sole_frames])
    anc = np.zeros((2, nj), np.bool_)       # joint j moves sole f
    for f in range(2):
        j = fj[f]
        while j > 0:
            anc[f, j] = True
            j = parent[j]
    return (parent, kind, Rpl, ppl, axis, qidx, col, mass, lever, fj, fR, fp, anc)


@njit(cache=True)
def _quat_to_rot(x, y, z, w, R):
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - z * w)
    R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w)
    R[2, 1] = 2 * (y * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def _axis_rot(a, th, R):
    """Rotation by ``th`` about the unit axis ``a`` (Rodrigues)."""
    c, s = np.cos(th), np.sin(th)
    t = 1.0 - c
    x, y, z = a[0], a[1], a[2]
    R[0, 0] = c + x * x * t
    R[0, 1] = x * y * t - z * s
    R[0, 2] = x * z * t + y * s
    R[1, 0] = y * x * t + z * s
    R[1, 1] = c + y * y * t
    R[1, 2] = y * z * t - x * s
    R[2, 0] = z * x * t - y * s
    R[2, 1] = z * y * t + x * s
    R[2, 2] = c + z * z * t


@njit(cache=True)
def _mm(A, B):
    """3x3 product (numba's ``@`` calls BLAS, slow at this size)."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@njit(cache=True)
def _mmt(A, B):
    """A B^T, 3x3."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    return C


@njit(cache=True)
def _mv(A, v):
    """3x3 times 3-vector."""
    return np.array([A[0, 0] * v[0] + A[0, 1] * v[1] + A[0, 2] * v[2],
                     A[1, 0] * v[0] + A[1, 1] * v[1] + A[1, 2] * v[2],
                     A[2, 0] * v[0] + A[2, 1] * v[1] + A[2, 2] * v[2]])


@njit(cache=True)
def forward(q, parent, kind, Rpl, ppl, axis, qidx, mass, lever, oR, op):
    """World placements (``oR``, ``op``: (nj, 3, 3), (nj, 3)) of every joint
    for the Pinocchio configuration ``q``; returns the CoM (3,).  Written
    out in scalar loops: numba's small-array temporaries cost more than the
    arithmetic."""
    nj = len(parent)
    Rj = np.empty((3, 3))
    T = np.empty((3, 3))
    com = np.zeros(3)
    mt = 0.0
    for j in range(1, nj):
        i = qidx[j]
        if kind[j] == FREE:
            _quat_to_rot(q[i + 3], q[i + 4], q[i + 5], q[i + 6], oR[j])
            for r in range(3):
                op[j, r] = q[i + r]
        else:
            p = parent[j]
            _axis_rot(axis[j], q[i], Rj)
            for r in range(3):
                for c in range(3):
                    T[r, c] = Rpl[j, r, 0] * Rj[0, c] + Rpl[j, r, 1] * Rj[1, c] \
                        + Rpl[j, r, 2] * Rj[2, c]
            for r in range(3):
                op[j, r] = op[p, r] + oR[p, r, 0] * ppl[j, 0] + oR[p, r, 1] * ppl[j, 1] \
                    + oR[p, r, 2] * ppl[j, 2]
                for c in range(3):
                    oR[j, r, c] = oR[p, r, 0] * T[0, c] + oR[p, r, 1] * T[1, c] \
                        + oR[p, r, 2] * T[2, c]
        for r in range(3):
            com[r] += mass[j] * (op[j, r] + oR[j, r, 0] * lever[j, 0]
                                 + oR[j, r, 1] * lever[j, 1] + oR[j, r, 2] * lever[j, 2])
        mt += mass[j]
    return com / mt


@njit(cache=True)
def log3(R):
    """so(3) logarithm (rotation vector) of ``R``, angles below pi."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    th = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-4:
        return 0.5 * (1.0 + th * th / 6.0) * v
    return th / (2.0 * np.sin(th)) * v


@njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def task(q, tg, tree, oR, op, e, J, want_jac):
    """Task errors ``e`` (18,) of the configuration ``q`` for the packed
    targets ``tg`` (36,: left sole position, rotation (row-major), right
    sole position, rotation, pelvis rotation, pelvis height, CoM x y), the
    Jacobian ``J`` (18, 18) of the achieved tasks if ``want_jac``; returns
    (position residual m, orientation residual rad, CoM (3,))."""
    pf = np.empty((2, 3))
    pos, rot, com = errors(q, tg, tree, oR, op, pf, e)
    if want_jac:
        jacobian(tree, oR, op, pf, com, J)
    return pos, rot, com


@njit(cache=True)
def errors(q, tg, tree, oR, op, pf, e):
    """Forward kinematics of ``q`` and the task errors (see :func:`task`);
    the sole positions into ``pf`` (2, 3)."""
    parent, kind, Rpl, ppl, axis, qidx, col, mass, lever, fj, fR, fp, anc = tree
    com = forward(q, parent, kind, Rpl, ppl, axis, qidx, mass, lever, oR, op)
    for f in range(2):
        j = fj[f]
        Rf = _mm(oR[j], fR[f])
        pf[f] = op[j] + _mv(oR[j], fp[f])
        r0 = 6 * f
        t0 = 12 * f
        e[r0:r0 + 3] = tg[t0:t0 + 3] - pf[f]
        e[r0 + 3:r0 + 6] = log3(_mmt(tg[t0 + 3:t0 + 12].reshape(3, 3), Rf))
    e[12:15] = log3(_mmt(tg[24:33].reshape(3, 3), oR[1]))
    e[15] = tg[33] - op[1, 2]
    e[16] = tg[34] - com[0]
    e[17] = tg[35] - com[1]
    pos = 0.0
    for i in (0, 1, 2, 6, 7, 8, 15, 16, 17):
        pos = max(pos, abs(e[i]))
    rot = 0.0
    for i in (3, 9, 12):
        rot = max(rot, np.sqrt(e[i] ** 2 + e[i + 1] ** 2 + e[i + 2] ** 2))
    return pos, rot, com


@njit(cache=True)
def _cross_col(a, b, J, r, c):
    """J[r:r+3, c] = a x b."""
    J[r, c] = a[1] * b[2] - a[2] * b[1]
    J[r + 1, c] = a[2] * b[0] - a[0] * b[2]
    J[r + 2, c] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def jacobian(tree, oR, op, pf, com, J):
    """The Jacobian (18, 18) of the tasks in the variables at the placements
    of the last :func:`errors` call."""
    parent, kind, Rpl, ppl, axis, qidx, col, mass, lever, fj, fR, fp, anc = tree
    nj = len(parent)
    J[:] = 0.0
    R, pr = oR[1], op[1]
    mt = mass[1:].sum()
    d = np.empty(3)
    a = np.empty(3)
    for f in range(2):
        r0 = 6 * f
        J[r0:r0 + 3, 0:3] = R
        J[r0 + 3:r0 + 6, 3:6] = R
        for r in range(3):
            d[r] = pf[f, r] - pr[r]
        for k in range(3):
            _cross_col(R[:, k], d, J, r0, 3 + k)
    J[12:15, 3:6] = R
    J[15, 0:3] = R[2]
    J[16:18, 0:3] = R[0:2]
    cj = np.empty((3, 1))
    for k in range(3):
        _cross_col(R[:, k], com - pr, cj, 0, 0)
        J[16, 3 + k] = cj[0, 0]
        J[17, 3 + k] = cj[1, 0]
    # subtree mass and mass moment (sum m c) of every joint
    msub = mass.copy()
    ssub = np.empty((nj, 3))
    for j in range(nj):
        for r in range(3):
            ssub[j, r] = mass[j] * (op[j, r] + oR[j, r, 0] * lever[j, 0]
                                    + oR[j, r, 1] * lever[j, 1] + oR[j, r, 2] * lever[j, 2])
    for j in range(nj - 1, 1, -1):
        msub[parent[j]] += msub[j]
        for r in range(3):
            ssub[parent[j], r] += ssub[j, r]
    for j in range(2, nj):
        c = col[j]
        if c < 0:
            continue
        for r in range(3):
            a[r] = oR[j, r, 0] * axis[j, 0] + oR[j, r, 1] * axis[j, 1] + oR[j, r, 2] * axis[j, 2]
        for f in range(2):
            if anc[f, j]:
                for r in range(3):
                    d[r] = pf[f, r] - op[j, r]
                _cross_col(a, d, J, 6 * f, c)
                for r in range(3):
                    J[6 * f + 3 + r, c] = a[r]
        for r in range(3):
            d[r] = (ssub[j, r] - msub[j] * op[j, r]) / mt
        _cross_col(a, d, cj, 0, 0)
        J[16, c] = cj[0, 0]
        J[17, c] = cj[1, 0]


@njit(cache=True)
def _chol_solve(A, b):
    """Solve A x = b for symmetric positive definite ``A`` by Cholesky, in
    place (``A`` becomes its factor, ``b`` the solution): at 18 x 18, LAPACK's
    call overhead is more than the arithmetic."""
    n = len(b)
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]


@njit(cache=True)
def _normal(J, e, lam, H, g):
    """H = J'J + lam I, g = J'e (lower triangle and diagonal of H filled,
    the upper mirrored)."""
    n, m = J.shape[1], J.shape[0]
    for i in range(n):
        s = 0.0
        for r in range(m):
            s += J[r, i] * e[r]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for r in range(m):
                s += J[r, i] * J[r, j]
            H[i, j] = s
            H[j, i] = s
        H[i, i] += lam


@njit(cache=True)
def box_dls(H, g, lo, hi):
    """argmin 1/2 x'Hx - g'x subject to lo <= x <= hi (``H`` symmetric
    positive definite, lo <= 0 <= hi), by the primal active-set method: from
    x = 0, solve for the free variables with the bound ones held; a step
    that leaves the box stops at the first bound, which joins the working
    set; a working bound whose multiplier has the wrong sign is released.
    Returns (x, number of bounds active at x)."""
    n = len(g)
    x = g.copy()
    L = H.copy()
    _chol_solve(L, x)
    if np.all(x >= lo) and np.all(x <= hi):
        return x, 0                      # no bound in the way (the usual case)
    x = np.zeros(n)
    w = np.zeros(n, np.int64)            # 0 free, -1 at lo, +1 at hi
    tol = 1e-13 * (np.abs(g).max() + 1e-300)
    for _ in range(8 * n + 8):
        F = np.nonzero(w == 0)[0]
        B = np.nonzero(w != 0)[0]
        rhs = g[F] - H[F][:, B] @ x[B]
        p = np.linalg.solve(H[F][:, F], rhs)
        alpha, block, side = 1.0, -1, 0
        for ii in range(len(F)):
            i = F[ii]
            d = p[ii] - x[i]
            if p[ii] < lo[i] and d < 0:
                a = (lo[i] - x[i]) / d
                if a < alpha:
                    alpha, block, side = a, i, -1
            elif p[ii] > hi[i] and d > 0:
                a = (hi[i] - x[i]) / d
                if a < alpha:
                    alpha, block, side = a, i, 1
        for ii in range(len(F)):
            i = F[ii]
            x[i] += alpha * (p[ii] - x[i])
        if block >= 0:
            x[block] = lo[block] if side < 0 else hi[block]
            w[block] = side
            continue
        grad = H @ x - g
        worst, wi = tol, -1
        for i in B:
            viol = -grad[i] if w[i] < 0 else grad[i]
            if viol > worst:
                worst, wi = viol, i
        if wi < 0:
            break
        w[wi] = 0
    return x, int(np.count_nonzero(w))


@njit(cache=True)
def _quat_mul(a, b):
    """Hamilton product of quaternions in (x, y, z, w) order."""
    return np.array([a[3] * b[0] + b[3] * a[0] + a[1] * b[2] - a[2] * b[1],
                     a[3] * b[1] + b[3] * a[1] + a[2] * b[0] - a[0] * b[2],
                     a[3] * b[2] + b[3] * a[2] + a[0] * b[1] - a[1] * b[0],
                     a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2]])


@njit(cache=True)
def integrate_root(q, v):
    """``q[0:7] (+) v[0:6]``: the free-flyer root moved by the local twist
    ``v`` (SE(3) exponential, as ``pinocchio.integrate``), in place."""
    w = v[3:6]
    th = np.sqrt(w @ w)
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-6:
        V = np.eye(3) + 0.5 * W + _mm(W, W) / 6.0
        s2, c2 = 0.5 * (1.0 - th * th / 24.0), np.cos(0.5 * th)
    else:
        V = np.eye(3) + (1 - np.cos(th)) / th ** 2 * W + (th - np.sin(th)) / th ** 3 * _mm(W, W)
        s2, c2 = np.sin(0.5 * th) / th, np.cos(0.5 * th)
    R = np.empty((3, 3))
    _quat_to_rot(q[3], q[4], q[5], q[6], R)
    q[0:3] += _mv(R, _mv(V, v[0:3]))
    dq = np.array([s2 * w[0], s2 * w[1], s2 * w[2], c2])
    qn = _quat_mul(q[3:7], dq)
    q[3:7] = qn / np.sqrt(qn @ qn)


@njit(cache=True)
def predict(q0, q1, vqi, out):
    """Constant-velocity prediction from two configurations: the root's
    ``M1 M0^-1 M1`` (SE(3)), the joints ``2 q1 - q0``."""
    out[:] = 2.0 * q1 - q0
    R0 = np.empty((3, 3))
    R1 = np.empty((3, 3))
    _quat_to_rot(q0[3], q0[4], q0[5], q0[6], R0)
    _quat_to_rot(q1[3], q1[4], q1[5], q1[6], R1)
    out[0:3] = q1[0:3] + _mv(_mmt(R1, R0), q1[0:3] - q0[0:3])
    c0 = np.array([-q0[3], -q0[4], -q0[5], q0[6]])
    qq = _quat_mul(q1[3:7], _quat_mul(c0, q1[3:7]))
    out[3:7] = qq / np.sqrt(qq @ qq)


@njit(cache=True)
def solve_frame(q, tg, lo, hi, qmin, vqi, tree, tol, max_iter, damping, step_max, oR, op, w):
    """Damped least squares (Levenberg-Marquardt damping ``damping + 1e-2
    |e|^2``) on the 18 tasks, the 12 leg joints ``q[vqi]`` kept in
    [``lo``, ``hi``]; Newton steps scaled to at most ``step_max`` (max norm),
    then each joint raised to ``qmin`` if below (the knee's branch rule, a
    clamp after the step, not a bound of the step's problem), until both residuals are below ``tol`` or ``max_iter`` steps.  ``q`` is
    changed in place; returns (pos residual, rot residual, iterations, CoM,
    bounds active in the last step).  ``w`` (18,): the task rows' weights
    (the step minimises ``|W (J dq - e)|^2``): they matter only where a
    bound keeps the tasks from being met exactly (the system is square);
    all ones is the unweighted step bit for bit.  The residuals are of the
    unweighted errors."""
    e = np.empty(NT)
    J = np.empty((NT, NX))
    pf = np.empty((2, 3))
    H = np.empty((NX, NX))
    g = np.empty(NX)
    lod = np.full(NX, -np.inf)
    hid = np.full(NX, np.inf)
    v = np.empty(NX)
    for i in range(len(vqi)):
        q[vqi[i]] = min(max(q[vqi[i]], lo[i]), hi[i])
    soft = False                       # weighted rows: the residual need not vanish,
    for i in range(NT):                # so also stop when the step has (1e-10 rad)
        if w[i] != 1.0:
            soft = True
    it, nact, nrm = 0, 0, np.inf
    while True:
        pos, rot, com = errors(q, tg, tree, oR, op, pf, e)
        if max(pos, rot) < tol or it >= max_iter or (soft and nrm < 1e-10):
            return pos, rot, it, com, nact
        jacobian(tree, oR, op, pf, com, J)
        ee = 0.0
        for i in range(NT):
            if w[i] != 1.0:
                e[i] *= w[i]
                for c in range(NX):
                    J[i, c] *= w[i]
            ee += e[i] * e[i]
        _normal(J, e, damping + 1e-2 * ee, H, g)
        for i in range(len(vqi)):
            lod[6 + i] = lo[i] - q[vqi[i]]
            hid[6 + i] = hi[i] - q[vqi[i]]
        v[:], nact = box_dls(H, g, lod, hid)
        nrm = np.abs(v).max()
        if nrm > step_max:
            v *= step_max / nrm
        integrate_root(q, v)
        for i in range(len(vqi)):
            q[vqi[i]] = max(min(max(q[vqi[i]] + v[6 + i], lo[i]), hi[i]), qmin[i])
        it += 1


@njit(cache=True)
def solve_frames(q0, tgs, fidx, fval, qinit, use_init, lo, hi, qmin, vstep, vqi, tree,
                 tol, max_iter, damping, step_max, Q, pres, rres, its, com, nact, pin, W):
    """Every frame of a plan (targets ``tgs`` (n, 36), fixed joints
    ``q[fidx] = fval[k]``): warm start from ``qinit[k]`` if ``use_init``,
    else from the constant-velocity prediction of the last two solutions.
    The leg joints are boxed by the position limits [``lo``, ``hi``]; if the
    solution moves a joint by more than ``vstep`` (the speed limit times the
    frame interval) from ``Q[k-1]``, the frame is solved again from the same
    start with the box narrowed to ``Q[k-1] -+ vstep`` (so where no speed
    limit binds the result is the one without speed limits, bit for bit).
    ``pin`` (n, nv, 2): per frame, extra bounds [pin[k, i, 0], pin[k, i, 1]]
    of each leg joint (-inf, inf: none) intersected with the box (a joint
    pinned to a planned value, ``ik.accel_limited_pass``); ``W`` (n, 18):
    per frame the task weights of :func:`solve_frame`.
    Fills ``Q``, ``pres``, ``rres``, ``its``, ``com``, ``nact`` (bounds
    active in the last Newton step)."""
    n, nj, nv = len(tgs), len(tree[0]), len(vqi)
    oR = np.empty((nj, 3, 3))
    op = np.empty((nj, 3))
    q = q0.copy()
    lok = lo.copy()
    hik = hi.copy()
    lo1 = lo.copy()
    hi1 = hi.copy()
    for k in range(n):
        if use_init:
            q = qinit[k].copy()
        elif k >= 2:
            predict(Q[k - 2], Q[k - 1], vqi, q)
        q[fidx] = fval[k]
        qs = q.copy()
        for i in range(nv):
            lo1[i] = max(lo[i], pin[k, i, 0])
            hi1[i] = min(hi[i], pin[k, i, 1])
        pres[k], rres[k], its[k], com[k], nact[k] = solve_frame(
            q, tgs[k], lo1, hi1, qmin, vqi, tree, tol, max_iter, damping, step_max, oR, op,
            W[k])
        fast = False
        if k >= 1:
            for i in range(nv):
                if abs(q[vqi[i]] - Q[k - 1, vqi[i]]) > vstep[i]:
                    fast = True
        if fast:
            for i in range(nv):
                qp = Q[k - 1, vqi[i]]
                lok[i] = max(lo1[i], qp - vstep[i])
                hik[i] = min(hi1[i], qp + vstep[i])
                if lok[i] > hik[i]:      # a pin beyond the speed limit: the limit wins
                    lok[i] = hik[i] = min(max(qp, lo[i]), hi[i])
            q = qs
            pres[k], rres[k], its[k], com[k], nact[k] = solve_frame(
                q, tgs[k], lok, hik, qmin, vqi, tree, tol, max_iter, damping, step_max, oR, op,
                W[k])
        Q[k] = q
