"""The CA's link check (``smm_pin.ca.links``): close components are not merged.

References are independent of the CA: frankik's closed form (``panda_pose_reference``)
and two parallel planes, where the answer is analytic.
"""

from __future__ import annotations

import numpy as np
from reference import panda_pose_reference, random_reachable

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.ca.links import CUT, JOINED, descend
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.kinematics.batch_task import batch_task, newton_project


def test_close_sheets_of_a_panda_pose_are_not_merged(panda):
    """Seed 91 of ``random_reachable``: nine arcs, two pairs 0.086 rad apart at cell 0.1.

    Face adjacency alone counted five (and said complete); the walks cut the links
    between sheets, and the count is the closed form's.
    """
    placement = panda.frame_placement(random_reachable(panda, 91))
    ref = panda_pose_reference(panda, placement)
    assert ref.valid and ref.count == 9
    ca = cellular_automata(smm_pin.PoseTask(panda, placement), cell=0.1)
    assert ca.info["links"]["cut"] >= 1  # the face graph did join two sheets
    assert ca.n_components == ref.count and ca.info["complete"] is True
    assert ca.info["links"]["undecided"] == 0
    assert smm_pin.PoseTask(panda, placement).errors(ca.q).max() <= 1e-9


def test_descend_joins_a_sheet_and_cuts_across_two(panda):
    """Walks between points of one arc reach; between two close arcs they stall."""
    placement = panda.frame_placement(random_reachable(panda, 91))
    task = smm_pin.PoseTask(panda, placement)
    ref = panda_pose_reference(panda, placement)
    bt = batch_task(task)
    pts, lab = ref.points, ref.labels
    # the closest pair of points on different arcs, and a same-arc pair as far apart
    best = (np.inf, 0, 0)
    for c in range(ref.count):
        other = np.flatnonzero(lab != c)
        dist, nn = WrappedKDTree(pts[other], panda.periodic).query(pts[lab == c])
        m = int(np.argmin(dist))
        if dist[m] < best[0]:
            best = (float(dist[m]), int(np.flatnonzero(lab == c)[m]), int(other[nn[m]]))
    gap, i, j = best
    assert gap < 0.15
    same = np.flatnonzero(lab == lab[i])
    k = same[np.argmin(np.abs(np.linalg.norm(pts[same] - pts[i], axis=1) - gap))]
    polished = newton_project(bt, np.stack([pts[i], pts[j], pts[k]]))
    assert polished.converged.all()
    q = polished.q
    out = descend(bt, q[[0, 0]], q[[1, 2]], cap=0.05)
    assert out.tolist() == [CUT, JOINED]
