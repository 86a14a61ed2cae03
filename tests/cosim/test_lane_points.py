"""RouteFrame.lane_points: the road frame's lane_point of many s at once, bit for bit
(the line of sight's lane samples, raqmdp.cosim.step_rules._hidden_from)."""

import numpy as np
import pytest

from raqmdp.cosim.scenario import load_scenario


@pytest.mark.parametrize("name", ["curved-ramp", "hazard-curve", "highway-ramp", "dense-highway"])
def test_lane_points_are_lane_point_of_each_s(name):
    frame = load_scenario(name).frame()
    for lane in range(frame.n_lanes):
        chain = frame._lane_chain.get(lane, [])
        ends = [o for _, o, _ in chain] + [o + k * la.length_m for la, o, k in chain]
        s = np.concatenate([np.linspace(-20.0, 4100.0, 1501), np.array(ends, dtype=float)])
        got = frame.lane_points(lane, s)
        for k, sk in enumerate(s):
            want = frame.lane_point(lane, float(sk))
            if want is None:
                assert np.isnan(got[k]).all(), (lane, sk)
            else:
                assert (float(got[k, 0]).hex(), float(got[k, 1]).hex()) == (
                    float(want[0]).hex(),
                    float(want[1]).hex(),
                ), (lane, sk)
