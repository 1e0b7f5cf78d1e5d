"""ZMP preview control: the table-cart ZMP follows a stepped reference and settles on it."""

import numpy as np

from pushlab.control.preview import PreviewController, preview_gains


def test_preview_gains_decay_over_the_horizon():
    g = preview_gains(0.005, 0.68, horizon_s=1.6)
    assert g.horizon == 320
    assert abs(g.gp[-1]) < 0.01 * abs(g.gp[0])


def test_cart_table_zmp_tracks_a_staircase_reference():
    g = preview_gains(0.005, 0.68)
    n = 1600
    ref = np.zeros((n + g.horizon, 2))
    ref[400:, 0] = 0.1
    ref[800:, 0] = 0.2
    ref[600:, 1] = -0.05
    pc = PreviewController(g, np.zeros(2))
    zmp = []
    for k in range(n):
        pc.step(ref[k], ref[k + 1 : k + 1 + g.horizon])
        zmp.append(pc.zmp())
    zmp = np.array(zmp)
    assert np.abs(zmp[1200:] - ref[1200:n]).max() < 1e-6  # settled exactly
    # anticipation: the COM starts moving before the reference steps (preview), ZMP error stays small
    assert np.abs(zmp[:, 0] - ref[:n, 0]).max() < 0.07
    assert pc.state[0, 0] > 0.199
