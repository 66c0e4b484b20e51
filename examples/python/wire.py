"""The loop's wire protocol for Python peers (iceoryx2 0.10's Python bindings).

The payload types, constants and service settings of hinf-wire (see the
protocol reference, docs/protocol.md, and hinf-wire/include/hinf_wire.h), and
the set-up both example peers share: the domain's config, the node, the five
services of a run.
"""

import ctypes
import os
import stat
import time

import iceoryx2 as iox2

# u64 on the wire.
U64_MASK = (1 << 64) - 1

# Every message carries it; a peer with another one is refused (reason 1).
PROTOCOL_VERSION = 2

# Measurement.status bits (plant -> controller).
LOCKSTEP = 1 << 0
EVENT_WAKE = 1 << 1
RESUME = 1 << 2
SAFE_ACTUATION = 1 << 3
CONTROLLER_LOST = 1 << 4
REJECTED = 1 << 5
FINAL = 1 << 6
LATE_ACTUATION = 1 << 7

# Actuation.status bits (controller -> plant).
SATURATED = 1 << 0
CTL_EVENT_WAKE = 1 << 1
GAP = 1 << 2
JOINED = 1 << 3
REFUSED = 1 << 4

# Hello.flags bits.
HELLO_EVENT_WAKE = 1 << 0

# Refusal reason codes.
REFUSAL_VERSION = 1
REFUSAL_PERIOD = 2
REFUSAL_IDENTITY = 3
REFUSAL_RUN_TAKEN = 4
REFUSAL_OTHER = 255
REFUSAL_NAMES = {1: "version", 2: "period", 3: "design_identity", 4: "run_taken"}

# The hello's plant identity when the controller does not know it.
NO_IDENTITY = 0

# Two periods are the same within this relative difference (hinf_wire::PERIOD_REL_TOL:
# one design's f64, written to text and parsed back at most).
PERIOD_REL_TOL = 1e-9

# Exit statuses of the loop's processes (hinf_loop::exit::Exit).
EXIT_DONE = 0
EXIT_FAILED = 1
EXIT_INVALID = 2
EXIT_PEER_LOST = 3
EXIT_INCOMPATIBLE = 4
EXIT_STOPPED = 5
EXIT_RUN_TAKEN = 6

# Service creation settings of a conforming peer (hinf_wire::transport).
HISTORY_SIZE = 0
SERVICE_MAX_BUFFER = 8
MAX_PUBLISHERS = 1
MAX_SUBSCRIBERS = 2

# The longest single wait on an event before the waiter looks again
# (hinf_wire::transport::MAX_EVENT_WAIT).
MAX_EVENT_WAIT_MS = 100

# iceoryx2's global management segment: made 0600 after node creation, as
# our processes do (iceoryx2 creates it 0666).
SHM_DIR = "/dev/shm"
GLOBAL_MGMT_SUFFIX = ".global_mgmt"


class Measurement(ctypes.Structure):
    """y[k] and r[k], plant -> controller (80 bytes, alignment 8, native endianness)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("reason", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("session", ctypes.c_uint64),
        ("plant", ctypes.c_uint64),
        ("t", ctypes.c_double),
        ("ts", ctypes.c_double),
        ("y", ctypes.c_double),
        ("r", ctypes.c_double),
        ("u_applied", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 payload type name (hinf_wire::MEASUREMENT_TYPE_NAME)."""
        return "hinf::wire::Measurement"


class Actuation(ctypes.Structure):
    """u[k], controller -> plant (48 bytes, alignment 8)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("reason", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("session", ctypes.c_uint64),
        ("plant", ctypes.c_uint64),
        ("u", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 payload type name (hinf_wire::ACTUATION_TYPE_NAME)."""
        return "hinf::wire::Actuation"


class Hello(ctypes.Structure):
    """A controller announcing itself (40 bytes, alignment 8)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("session", ctypes.c_uint64),
        ("pid", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("ts", ctypes.c_double),
        ("plant_identity", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 payload type name (hinf_wire::HELLO_TYPE_NAME)."""
        return "hinf::wire::Hello"


assert ctypes.sizeof(Measurement) == 80 and ctypes.alignment(Measurement) == 8
assert ctypes.sizeof(Actuation) == 48 and ctypes.alignment(Actuation) == 8
assert ctypes.sizeof(Hello) == 40 and ctypes.alignment(Hello) == 8


def same_period(a: float, b: float) -> bool:
    """hinf_wire::same_period: false for NaN."""
    return abs(a - b) <= PERIOD_REL_TOL * max(abs(a), abs(b))


def fresh_nonce() -> int:
    """A number unique to this process and moment, never 0 (a session, a plant instance)."""
    return (((os.getpid() << 32) ^ time.monotonic_ns()) & U64_MASK) | 1


class Run:
    """A node of this user's domain and the five services of run `run_id`."""

    def __init__(self, config_path: str, run_id: str, node_name: str):
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        config = iox2.config.from_file(iox2.FilePath.new(config_path))
        self.prefix = _prefix_of(config_path)
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(node_name))
            .config(config)
            .create(iox2.ServiceType.Ipc)
        )
        self._guard_global_mgmt()
        self.y = self._pubsub(f"hinf/{run_id}/y", Measurement)
        self.u = self._pubsub(f"hinf/{run_id}/u", Actuation)
        self.hello = self._pubsub(f"hinf/{run_id}/hello", Hello)
        self.y_ready = self._event(f"hinf/{run_id}/y-ready")
        self.u_ready = self._event(f"hinf/{run_id}/u-ready")

    def _pubsub(self, name, payload):
        return (
            self.node.service_builder(iox2.ServiceName.new(name))
            .publish_subscribe(payload)
            .history_size(HISTORY_SIZE)
            .subscriber_max_buffer_size(SERVICE_MAX_BUFFER)
            .enable_safe_overflow(True)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .open_or_create()
        )

    def _event(self, name):
        return self.node.service_builder(iox2.ServiceName.new(name)).event().open_or_create()

    def _guard_global_mgmt(self):
        if self.prefix is None:
            return
        for f in os.listdir(SHM_DIR):
            if f.startswith(self.prefix) and f.endswith(GLOBAL_MGMT_SUFFIX):
                path = os.path.join(SHM_DIR, f)
                st = os.lstat(path)
                if stat.S_ISREG(st.st_mode) and st.st_uid == os.geteuid():
                    os.chmod(path, 0o600)


def _prefix_of(config_path: str):
    """The domain's prefix (`global.prefix`) from its config file, if it is there."""
    with open(config_path, encoding="utf-8") as f:
        section = None
        for line in f:
            line = line.strip()
            if line.startswith("["):
                section = line.strip("[]")
            elif section == "global" and line.startswith("prefix"):
                return line.split("=", 1)[1].strip().strip("'\"")
    return None


def take(subscriber, payload):
    """The oldest unread sample as a copy of `payload`, or None."""
    sample = subscriber.receive()
    if sample is None:
        return None
    value = payload()
    ctypes.memmove(ctypes.byref(value), sample.payload_ptr, ctypes.sizeof(payload))
    sample.delete()
    return value


def wait(listener, timeout_ms: int):
    """Block on `listener` for up to `timeout_ms` (an event or the timeout)."""
    listener.timed_wait(iox2.Duration.from_millis(timeout_ms))
