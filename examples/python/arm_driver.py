"""An arm driver for the lhvp executor in Python, on iceoryx2's binding:
it follows ``<prefix>/arm/joint_setpoint`` (ideal tracking) and publishes
``<prefix>/arm/joint_state`` at ``--rate-hz``, refusing (not following) a
setpoint that is not finite, has the wrong joint count, or goes back in its
sequence. A real driver would command its arm here instead, and check every
setpoint against the arm's limits (README, "On the robot").

    python3 arm_driver.py --prefix lhvp --robot hw/spot/robot.toml --pose ready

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="lhvp")
    ap.add_argument("--robot", required=True, help="robot.toml, for its [poses]")
    ap.add_argument("--pose", default="ready", help="the [poses] entry the arm starts at")
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--max-s", type=float, default=600.0)
    a = ap.parse_args()
    with open(a.robot, "rb") as f:
        q = [float(v) for v in tomllib.load(f)["poses"][a.pose]]
    n_joints = len(q)
    qd = [0.0] * n_joints

    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.append(1))
    node = lhvp_peer.node("arm_py")
    sub = lhvp_peer.service(node, f"{a.prefix}/arm/joint_setpoint", lhvp_msgs.JointSetpointMsg).subscriber_builder().create()
    pub = lhvp_peer.service(node, f"{a.prefix}/arm/joint_state", lhvp_msgs.JointStateMsg).publisher_builder().create()

    period = int(1e9 / a.rate_hz)
    deadline = time.monotonic_ns()
    end = deadline + int(a.max_s * 1e9)
    seq, last_seq, followed, refused = 0, None, 0, 0
    while not stop and deadline < end:
        deadline += period
        lhvp_peer.sleep_until(deadline)
        while True:
            sample = sub.receive()
            if sample is None:
                break
            m = sample.payload().contents
            ok = (
                m.n_joints == n_joints
                and (last_seq is None or m.seq > last_seq)
                and all(math.isfinite(m.q[i]) and math.isfinite(m.qd[i]) for i in range(n_joints))
            )
            if ok:
                last_seq = m.seq
                q = [m.q[i] for i in range(n_joints)]
                qd = [m.qd[i] for i in range(n_joints)]
                followed += 1
            else:
                refused += 1
        seq += 1
        msg = lhvp_msgs.JointStateMsg(seq=seq, stamp_ns=time.monotonic_ns(), n_joints=n_joints)
        for i in range(n_joints):
            msg.q[i] = q[i]
            msg.qd[i] = qd[i]
        msg.publish_ns = time.monotonic_ns()
        pub.send_copy(msg)
    print(json.dumps({"joint_states": seq, "setpoints_followed": followed, "setpoints_refused": refused}))


if __name__ == "__main__":
    main()
