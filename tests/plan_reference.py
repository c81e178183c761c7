"""An independent optimum for the planner's tests: a yaw + planar 3R arm in closed form.

The arm: a yaw joint (z, continuous) at height H, then three pitch joints with links
L2, L3 and a tool L4. At a tool position p = (x, y, z) the self-motion (r = 1) is
parametrised in closed form by the tool's pitch φ = q2 + q3 + q4 and two signs: the
yaw branch (the arm faces p, ρ = +√(x² + y²), or faces away, ρ = −√(x² + y²)) and
the elbow. The wrist w = (ρ − L4 cos φ, z − H − L4 sin φ) is reached by the 2R arm
L2, L3. Every closed-form configuration is checked against Pinocchio's FK.

The reference optimum: brute force over a fine φ grid (every branch, every joint
limit), a dense dynamic program over the layers (open, fixed start), Dijkstra from
every start on a layered copy of the graph (cyclic), then a continuous refinement of
the φ values with SLSQP under the step bound, limits and the closed form's domain.
It shares no code with :mod:`smm_pin.motion.plan`.

The arm also gets a sweep plugin (q4 swept, four branches) so that the planner can
use the sweep, the complete finder it uses on dh5 and the Panda, in quick tests.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from smm_pin.sweep import Solutions, SweepPlugin

H, L2, L3, L4 = 0.3, 0.5, 0.4, 0.3


def _cylinder(length: float, radius: float = 0.02) -> str:
    """A link's collision cylinder along its x axis, from 0 to ``length``."""
    return (
        f'<collision><origin xyz="{length / 2} 0 0" rpy="0 1.5707963267948966 0"/>'
        f'<geometry><cylinder radius="{radius}" length="{length}"/></geometry></collision>'
    )


def arm_urdf(
    limits: tuple[float, float, float] = (2.8, 2.8, 2.8), lower=None, geometry: bool = False
) -> str:
    lo = [-v for v in limits] if lower is None else list(lower)
    joints = [
        f'<joint name="yaw" type="continuous"><parent link="base"/><child link="l1"/>'
        f'<origin xyz="0 0 {H}"/><axis xyz="0 0 1"/></joint>'
    ]
    for name, parent, child, x, lo_i, hi_i in (
        ("j2", "l1", "l2", 0.0, lo[0], limits[0]),
        ("j3", "l2", "l3", L2, lo[1], limits[1]),
        ("j4", "l3", "l4", L3, lo[2], limits[2]),
    ):
        joints.append(
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{x} 0 0"/><axis xyz="0 -1 0"/>'
            f'<limit lower="{lo_i}" upper="{hi_i}" effort="1" velocity="1"/></joint>'
        )
    joints.append(
        f'<joint name="tool" type="fixed"><parent link="l4"/><child link="ee"/>'
        f'<origin xyz="{L4} 0 0"/></joint>'
    )
    body = {"l2": _cylinder(L2), "l3": _cylinder(L3), "l4": _cylinder(L4)} if geometry else {}
    links = "".join(
        f'<link name="{n}">{body.get(n, "")}</link>' for n in ("base", "l1", "l2", "l3", "l4", "ee")
    )
    return f'<robot name="yaw3r">{links}{"".join(joints)}</robot>'


def wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def forward(q):
    q = np.atleast_2d(q)
    yaw, a2, a3, a4 = q.T
    rho = L2 * np.cos(a2) + L3 * np.cos(a2 + a3) + L4 * np.cos(a2 + a3 + a4)
    z = H + L2 * np.sin(a2) + L3 * np.sin(a2 + a3) + L4 * np.sin(a2 + a3 + a4)
    return np.stack([rho * np.cos(yaw), rho * np.sin(yaw), z], axis=1)


def closed_form(p, phi):
    """Configurations (M, 4 branches, 4) and validity (M, 4) at tool pitches φ (M,)."""
    phi = np.asarray(phi, dtype=float)
    x, y, z = p
    out = np.full((phi.size, 4, 4), np.nan)
    valid = np.zeros((phi.size, 4), dtype=bool)
    for yb, sign in enumerate((1.0, -1.0)):
        rho = sign * np.hypot(x, y)
        yaw = np.arctan2(y, x) + (0.0 if sign > 0 else np.pi)
        wx, wz = rho - L4 * np.cos(phi), z - H - L4 * np.sin(phi)
        c3 = (wx**2 + wz**2 - L2**2 - L3**2) / (2 * L2 * L3)
        ok = np.abs(c3) <= 1.0
        for eb, es in enumerate((1.0, -1.0)):
            a3 = es * np.arccos(np.clip(c3, -1, 1))
            a2 = np.arctan2(wz, wx) - np.arctan2(L3 * np.sin(a3), L2 + L3 * np.cos(a3))
            a4 = phi - a2 - a3
            b = 2 * yb + eb
            out[:, b] = wrap(np.stack([np.full_like(phi, yaw), a2, a3, a4], axis=1))
            valid[:, b] = ok
    return out, valid


class Yaw3RPlugin(SweepPlugin):
    """The test arm for the sweep: q4 swept; branches (yaw ±) × (elbow ±)."""

    name = "yaw3r-test"
    description = "yaw + planar 3R test arm (tests only)"
    task_kinds = ("position",)
    n_joints = 4
    swept = (3,)
    n_branches = 4
    folds = (((0, 1), (2, 3)),)

    def forward(self, q):
        return forward(np.asarray(q, dtype=float).reshape(-1, 4))

    def solve(self, target, params):
        a4 = wrap(np.asarray(params, dtype=float).reshape(-1))
        x, y, z = (float(v) for v in target)
        # joint 3 to tool: one link of length ℓ at angle β from link 3
        lx, lz = L3 + L4 * np.cos(a4), L4 * np.sin(a4)
        ell, beta = np.hypot(lx, lz), np.arctan2(lz, lx)
        q = np.full((a4.size, 4, 4), np.nan)
        margins = np.zeros((a4.size, 1))
        valid = np.zeros((a4.size, 4), dtype=bool)
        for yb, sign in enumerate((1.0, -1.0)):
            rho = sign * np.hypot(x, y)
            yaw = np.arctan2(y, x) + (0.0 if sign > 0 else np.pi)
            c = (rho**2 + (z - H) ** 2 - L2**2 - ell**2) / (2 * L2 * ell)
            margins[:, 0] = 1.0 - c**2
            ok = np.abs(c) <= 1.0
            for eb, es in enumerate((1.0, -1.0)):
                g = es * np.arccos(np.clip(c, -1, 1))  # the 2R elbow angle (link 2 to ℓ)
                a2 = np.arctan2(z - H, rho) - np.arctan2(ell * np.sin(g), L2 + ell * np.cos(g))
                b = 2 * yb + eb
                q[:, b] = wrap(np.stack([np.full_like(a4, yaw), a2, g - beta, a4], axis=1))
                valid[:, b] = ok
        return Solutions(q, valid, margins)


# -- the brute-force reference ---------------------------------------------------------


def layers(waypoints, m, lower, upper):
    """Per waypoint: configurations (N, 4), their (φ, branch), within the limits."""
    phi = np.linspace(-np.pi, np.pi, m, endpoint=False)
    out = []
    for p in waypoints:
        q, ok = closed_form(p, phi)
        inside = np.all((q[..., 1:] >= lower[1:]) & (q[..., 1:] <= upper[1:]), axis=-1)
        keep = ok & inside
        idx = np.argwhere(keep)
        out.append((q[keep], phi[idx[:, 0]], idx[:, 1]))
    return out


def step_matrix(a, b, max_step):
    """Dense cost (A, B): ‖wrap(b − a)‖₂ where |wrap(b − a)|∞ ≤ max_step, else inf."""
    d = wrap(b[None, :, :] - a[:, None, :])
    cost = np.sqrt((d**2).sum(axis=2))
    cost[np.abs(d).max(axis=2) > max_step] = np.inf
    return cost


def dp_open(lay, max_step, start_index=None):
    """Exact optimum over the fine grid: (cost, node per layer) or (inf, dead layer)."""
    d = np.zeros(len(lay[0][0]))
    if start_index is not None:
        d = np.full(d.size, np.inf)
        d[start_index] = 0.0
    backs = []
    for k in range(len(lay) - 1):
        c = step_matrix(lay[k][0], lay[k + 1][0], max_step)
        tot = d[:, None] + c
        backs.append(np.argmin(tot, axis=0))
        d = tot.min(axis=0)
        if not np.isfinite(d).any():
            return np.inf, k + 1
    nodes = [int(np.argmin(d))]
    for back in reversed(backs):
        nodes.append(int(back[nodes[-1]]))
    return float(d.min()), nodes[::-1]


def dp_cyclic(lay, max_step):
    """Exact cyclic optimum over the fine grid by Dijkstra from every start."""
    sizes = [len(x[0]) for x in lay] + [len(lay[0][0])]
    offs = np.concatenate([[0], np.cumsum(sizes)])
    rows, cols, vals = [], [], []
    for k in range(len(lay)):
        nxt = lay[(k + 1) % len(lay)][0]
        c = step_matrix(lay[k][0], nxt, max_step)
        i, j = np.nonzero(np.isfinite(c))
        rows.append(i + offs[k])
        cols.append(j + offs[k + 1])
        vals.append(np.maximum(c[i, j], 1e-15))
    g = csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(offs[-1], offs[-1]),
    )
    starts = np.arange(sizes[0])
    dist, pred = dijkstra(g, indices=starts, return_predecessors=True)
    loop = dist[starts, offs[-2] + starts]
    s = int(np.argmin(loop))
    if not np.isfinite(loop[s]):
        return np.inf, None
    node, path = int(offs[-2] + s), []
    while node >= 0:
        path.append(node)
        node = int(pred[s, node])
    path = path[::-1][:-1]
    return float(loop[s]), [int(v - offs[k]) for k, v in enumerate(path)]


def configs_at(waypoints, phi, branches):
    """Closed-form configurations (K, 4) and elbow margins 1 − c3² (K,), one branch each."""
    p = np.asarray(waypoints, dtype=float)
    b = np.asarray(branches)
    sign = np.where(b < 2, 1.0, -1.0)
    rho = sign * np.hypot(p[:, 0], p[:, 1])
    yaw = np.arctan2(p[:, 1], p[:, 0]) + np.where(sign > 0, 0.0, np.pi)
    wx, wz = rho - L4 * np.cos(phi), p[:, 2] - H - L4 * np.sin(phi)
    c3 = (wx**2 + wz**2 - L2**2 - L3**2) / (2 * L2 * L3)
    a3 = np.where(b % 2 == 0, 1.0, -1.0) * np.arccos(np.clip(c3, -1, 1))
    a2 = np.arctan2(wz, wx) - np.arctan2(L3 * np.sin(a3), L2 + L3 * np.cos(a3))
    q = wrap(np.stack([yaw, a2, a3, phi - a2 - a3], axis=1))
    return q, 1.0 - c3**2


def refine(waypoints, lay, nodes, max_step, lower, upper, *, cyclic=False, fixed_first=False):
    """SLSQP on the φ values (branches fixed) from the grid optimum: the continuous cost."""
    phis = np.array([lay[k][1][n] for k, n in enumerate(nodes)])
    branches = np.array([int(lay[k][2][n]) for k, n in enumerate(nodes)])
    free = np.arange(1 if fixed_first else 0, len(nodes))

    def at(x):
        ph = phis.copy()
        ph[free] = x
        return configs_at(waypoints, ph, branches)

    def steps(q):
        nxt = np.roll(q, -1, axis=0) if cyclic else q[1:]
        return wrap(nxt - (q if cyclic else q[:-1]))

    def cost(x):
        d = steps(at(x)[0])
        return float(np.sqrt((d**2).sum(axis=1) + 1e-14).sum())

    def bounds_ok(x):
        q, margin = at(x)
        return np.concatenate(
            [
                (max_step - np.abs(steps(q))).ravel(),
                (q[:, 1:] - lower[1:]).ravel(),
                (upper[1:] - q[:, 1:]).ravel(),
                margin,
            ]
        )

    x0 = phis[free]
    res = minimize(
        cost,
        x0,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": bounds_ok}],
        options={"maxiter": 500, "ftol": 1e-13},
    )
    x = res.x if np.all(bounds_ok(res.x) >= -1e-9) else x0
    return min(cost(x), cost(x0)), at(x)[0]
