"""lhvp-msgs' payloads for Python's ctypes: the contract between the lhvp
executor and its peers over iceoryx2, laid out as the Rust crate lays them
out (#[repr(C)]).

Each class declares its iceoryx2 type name (``type_name()``): a peer
publishes or subscribes a service with these classes, or iceoryx2 refuses
the connection. The layout test of ``tools/gen-bindings`` holds every
field's offset and every size to the Rust crate's.

Times are CLOCK_MONOTONIC nanoseconds (``time.monotonic_ns()`` on Linux);
``seq`` rises by one per message.
"""

import ctypes

#: Joints a payload can carry (unused ones are zero).
MAX_JOINTS = 8

_JOINTS = ctypes.c_double * MAX_JOINTS


class OdometryMsg(ctypes.Structure):
    """``<prefix>/base/odometry``: pose and twist of the base in ``map``."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("x_m", ctypes.c_double),
        ("y_m", ctypes.c_double),
        ("yaw_rad", ctypes.c_double),
        ("v_mps", ctypes.c_double),
        ("yaw_rate_rps", ctypes.c_double),
        ("publish_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "lhvp::OdometryMsg::v1"


class JointStateMsg(ctypes.Structure):
    """``<prefix>/arm/joint_state``: measured joint positions and velocities."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("n_joints", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("q", _JOINTS),
        ("qd", _JOINTS),
        ("publish_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "lhvp::JointStateMsg::v1"


class JointSetpointMsg(ctypes.Structure):
    """``<prefix>/arm/joint_setpoint``: commanded positions, velocities and
    accelerations."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("n_joints", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("q", _JOINTS),
        ("qd", _JOINTS),
        ("qdd", _JOINTS),
        ("odom_publish_ns", ctypes.c_uint64),
        ("joints_publish_ns", ctypes.c_uint64),
        ("fresh", ctypes.c_uint32),
        ("reserved2", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "lhvp::JointSetpointMsg::v1"


class StatusMsg(ctypes.Structure):
    """``<prefix>/executor/status``: mode (0 Init, 1 Ready, 2 Running,
    3 Holding, 4 Faulted), hold reason, fault, step and counters."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("mode", ctypes.c_uint8),
        ("hold", ctypes.c_uint8),
        ("fault", ctypes.c_uint8),
        ("finished", ctypes.c_uint8),
        ("step", ctypes.c_uint32),
        ("views_on_time", ctypes.c_uint32),
        ("views_late", ctypes.c_uint32),
        ("views_missed", ctypes.c_uint32),
        ("adopted", ctypes.c_uint32),
        ("late_plans", ctypes.c_uint32),
        ("rejected", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "lhvp::StatusMsg::v1"


class TriggerMsg(ctypes.Structure):
    """``<prefix>/camera/trigger``: a frame to keep (kind 1 a planned view,
    2 a stream frame)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("kind", ctypes.c_uint32),
        ("step", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "lhvp::TriggerMsg::v1"


class PingMsg(ctypes.Structure):
    """``<prefix>/bench/ping``: a stamp, for the raw latency benchmark."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("publish_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "lhvp::PingMsg::v1"


#: Every payload.
PAYLOADS = [OdometryMsg, JointStateMsg, JointSetpointMsg, StatusMsg, TriggerMsg, PingMsg]
