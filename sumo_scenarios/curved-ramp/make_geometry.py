"""Writes curved-ramp.nod.xml and curved-ramp.edg.xml (the shapes of README.md).

The layout is experiment 2's straight layout (sumo_scenarios/highway-ramp: a main road
along x, the ramp from (185, -24) into junction M at x = 300, its last stretch beside
lane 0) laid on a road whose curvature changes along it, as a motorway's does: a left
curve of radius 900 m from x = 0 to 350, a straight to 520, a right curve of radius
1200 m to 1100, a straight to 1400. A point (x, y) of the straight layout goes to
C(x) + y N(x), C the curve's centre line (arc length x) and N its left normal, so
distances along the road and offsets from it are kept. Run from this folder:

    python make_geometry.py && netconvert --node-files curved-ramp.nod.xml \
        --edge-files curved-ramp.edg.xml --connection-files curved-ramp.con.xml \
        --offset.disable-normalization true --output-file curved-ramp.net.xml
"""

import math

PIECES = ((350.0, 1 / 900.0), (520.0, 0.0), (1100.0, -1 / 1200.0), (1400.0, 0.0))
STEP_M = 5.0  # shape points this far apart along the road [m]


def centre(x):
    """(point, heading) of the centre line at arc length x (integrated in small steps)."""
    px, py, h, at = 200.0, -150.0, math.radians(20.0), 0.0  # where and how it starts
    for end, k in PIECES:
        while at < min(x, end) - 1e-9:
            d = min(0.5, min(x, end) - at)
            if k == 0.0:
                px, py = px + d * math.cos(h), py + d * math.sin(h)
            else:
                r = 1.0 / k
                px += r * (math.sin(h + k * d) - math.sin(h))
                py -= r * (math.cos(h + k * d) - math.cos(h))
                h += k * d
            at += d
        if at >= x - 1e-9:
            break
    return (px, py), h


def place(x, y):
    (px, py), h = centre(x)
    return px - y * math.sin(h), py + y * math.cos(h)


def shape(points):
    """A straight-layout polyline, densified every STEP_M, laid on the curve."""
    dense = [points[0]]
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        n = max(1, int(math.hypot(x1 - x0, y1 - y0) // STEP_M))
        dense += [(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n) for i in range(1, n + 1)]
    return " ".join("%.2f,%.2f" % place(x, y) for x, y in dense)


NODES = {"start": (0.0, 0.0), "A": (240.0, 0.0), "M": (300.0, 0.0), "D": (700.0, 0.0),
         "X": (1000.0, 0.0), "end": (1400.0, 0.0), "rampStart": (140.0, -40.0),
         "S": (185.0, -24.0), "exitEnd": (1150.0, -60.0)}
EDGES = (  # id, from, to, lanes, priority, straight-layout shape
    ("approach_1", "start", "A", 2, 2, None),
    ("approach_2", "A", "M", 2, 2, None),
    ("merge_zone", "M", "D", 2, 2, None),
    ("onward", "D", "X", 3, 2, None),  # an auxiliary lane on the right, to the exit
    ("mainline", "X", "end", 2, 2, None),
    ("slip_1", "rampStart", "S", 1, 1, [(140.0, -40.0), (160.0, -33.0), (185.0, -24.0)]),
    ("slip_2", "S", "M", 1, 1, [(185.0, -24.0), (215.0, -12.0), (245.0, -7.0),
                               (300.0, -6.4)]),
    ("exit", "X", "exitEnd", 1, 1, [(1000.0, -6.4), (1060.0, -14.0), (1150.0, -60.0)]),
)

with open("curved-ramp.nod.xml", "w") as f:
    f.write('<?xml version="1.0" encoding="UTF-8"?>\n<!-- written by make_geometry.py -->\n'
            "<nodes>\n")
    for node, (x, y) in NODES.items():
        px, py = place(x, y)
        f.write(f'    <node id="{node}" x="{px:.2f}" y="{py:.2f}" type="priority"/>\n')
    f.write("</nodes>\n")
with open("curved-ramp.edg.xml", "w") as f:
    f.write('<?xml version="1.0" encoding="UTF-8"?>\n<!-- written by make_geometry.py -->\n'
            "<edges>\n")
    for edge, a, b, lanes, prio, pts in EDGES:
        pts = pts or [NODES[a], NODES[b]]
        f.write(f'    <edge id="{edge}" from="{a}" to="{b}" numLanes="{lanes}" speed="33.33" '
                f'priority="{prio}" shape="{shape(pts)}"/>\n')
    f.write("</edges>\n")
