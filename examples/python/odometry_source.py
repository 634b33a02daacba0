"""An odometry source for the lhvp executor in Python, on iceoryx2's
binding: a base that walks a scene's patrol path at ``--v-mps`` from
``--start-ns`` (CLOCK_MONOTONIC), publishing ``<prefix>/base/odometry`` at
``--rate-hz``, and stands at the path's end (or after ``--length-m``). A
real base would publish its own pose in ``map`` instead.

    python3 odometry_source.py --prefix lhvp --scene config/scenes/triangle.toml --path zigzag

It exits on SIGINT or SIGTERM, or after --max-s, printing what it did as
one JSON line.
"""

import argparse
import json
import math
import signal
import time
import tomllib

import lhvp_peer
from lhvp_peer import lhvp_msgs


def pose_at(points, s: float):
    """The pose ``s`` metres along the polyline ``points``: x, y, heading."""
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        d = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        if s <= d:
            f = s / d
            return x0 + f * (x1 - x0), y0 + f * (y1 - y0), yaw
        s -= d
    (x0, y0), (x1, y1) = points[-2], points[-1]
    return x1, y1, math.atan2(y1 - y0, x1 - x0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="lhvp")
    ap.add_argument("--scene", required=True, help="a scene file with the [[path]]")
    ap.add_argument("--path", required=True)
    ap.add_argument("--v-mps", type=float, default=0.5)
    ap.add_argument("--length-m", type=float, default=math.inf)
    ap.add_argument("--start-ns", type=int, default=None)
    ap.add_argument("--rate-hz", type=float, default=50.0)
    ap.add_argument("--max-s", type=float, default=600.0)
    a = ap.parse_args()
    with open(a.scene, "rb") as f:
        paths = {p["name"]: p for p in tomllib.load(f)["path"]}
    p = paths[a.path]
    points = [tuple(map(float, xy)) for xy in p["points_m"]]
    if p.get("closed"):
        points.append(points[0])
    total = sum(math.hypot(b[0] - a0[0], b[1] - a0[1]) for a0, b in zip(points, points[1:]))
    length = min(total, a.length_m)

    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.append(1))
    node = lhvp_peer.node("base_py")
    pub = lhvp_peer.service(node, f"{a.prefix}/base/odometry", lhvp_msgs.OdometryMsg).publisher_builder().create()

    t0 = a.start_ns if a.start_ns is not None else time.monotonic_ns()
    period = int(1e9 / a.rate_hz)
    deadline = time.monotonic_ns()
    end = deadline + int(a.max_s * 1e9)
    seq = 0
    while not stop and deadline < end:
        deadline += period
        lhvp_peer.sleep_until(deadline)
        now = time.monotonic_ns()
        s = min(max(0.0, (now - t0) * 1e-9 * a.v_mps), length)
        x, y, yaw = pose_at(points, s)
        moving = 0.0 < s < length
        seq += 1
        pub.send_copy(
            lhvp_msgs.OdometryMsg(
                seq=seq,
                stamp_ns=now,
                x_m=x,
                y_m=y,
                yaw_rad=yaw,
                v_mps=a.v_mps if moving else 0.0,
                yaw_rate_rps=0.0,
                publish_ns=time.monotonic_ns(),
            )
        )
    print(json.dumps({"odometry": seq, "walked_m": round(s, 3) if seq else 0.0}))


if __name__ == "__main__":
    main()
