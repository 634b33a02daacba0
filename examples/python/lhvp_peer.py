"""What a driver of the lhvp executor needs on iceoryx2's Python binding:
the executor's iceoryx2 config, and its services opened with the contract's
quality of service (lhvp-msgs' ``qos``), which the executor requires
exactly.

The payload classes are ``bindings/python/lhvp_msgs.py``.
"""

import os
import sys
import time

import iceoryx2 as iox2

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "bindings", "python"))
import lhvp_msgs  # noqa: E402

# lhvp-msgs' qos: safe overflow, one writer, 8 readers, 16 nodes, a buffer
# of 64, no history.
SAFE_OVERFLOW = True
MAX_PUBLISHERS = 1
MAX_SUBSCRIBERS = 8
MAX_NODES = 16
BUFFER = 64
HISTORY = 0


def root_dir() -> str:
    """The executor's iceoryx2 root: ``/tmp/lhvp-<uid>/``, or
    ``/tmp/lhvp-<uid>-NAME/`` in the namespace ``LHVP_IPC_NAMESPACE``
    names."""
    ns = os.environ.get("LHVP_IPC_NAMESPACE", "")
    return f"/tmp/lhvp-{os.getuid()}" + (f"-{ns}" if ns else "")


def config(timeout_s: float = 30.0):
    """The executor's iceoryx2 config, from ``<root>/iceoryx2.toml``, which
    the executor writes when it joins: waited for up to ``timeout_s``."""
    path = os.path.join(root_dir(), "iceoryx2.toml")
    deadline = time.monotonic() + timeout_s
    while not os.path.exists(path):
        if time.monotonic() > deadline:
            raise SystemExit(f"{path}: not there after {timeout_s} s (is the executor running?)")
        time.sleep(0.05)
    return iox2.config.from_file(iox2.FilePath.new(path))


def node(name: str):
    """A node of this process, on the executor's config."""
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .config(config())
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


def service(n, name: str, payload):
    """The service ``name`` of ``payload`` (a lhvp_msgs class), opened or
    created with the contract's quality of service."""
    return (
        n.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .enable_safe_overflow(SAFE_OVERFLOW)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .subscriber_max_buffer_size(BUFFER)
        .history_size(HISTORY)
        .open_or_create()
    )


def sleep_until(t_ns: int) -> None:
    """Sleep until CLOCK_MONOTONIC reaches ``t_ns``."""
    dt = (t_ns - time.monotonic_ns()) * 1e-9
    if dt > 0:
        time.sleep(dt)
