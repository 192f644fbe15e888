"""qgbus: small hand-written helpers around the generated `quadgrasp` LCM types (docs/bus.md).

The build copies this module beside the generated package (QG_LCMTYPES_PYTHON_DIR), so with
that folder on PYTHONPATH both `import quadgrasp` and `import qgbus` work.

- channel(base): bus channel name with the configurable prefix/suffix
- CHANNELS: base channel name -> message type
- decode(cls, data): strict decode; every malformed input raises ValueError
- types_hash(): XOR of all type fingerprints (heartbeat.types_hash), same as C++ qgbus::types_hash()
- status_name(code): "OK", "ERROR_MESH", ...
- in_private_bus(): True inside scripts/privbus
"""

import os
import re
import struct
from io import BytesIO

import quadgrasp

PRIVBUS_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=33554432"
MAX_MESSAGE_BYTES = quadgrasp.status.MAX_MESSAGE_BYTES

# Every generated type, in the order of lcmtypes/CMakeLists.txt.
TYPE_NAMES = (
    "status", "mesh_data", "object_load", "object_status", "planner_settings",
    "plan_request", "grasp_candidate", "grasp_plan", "execute_request", "execute_status",
    "trial_result", "arm_state", "snapshot_request", "snapshot", "heartbeat",
)
TYPES = tuple(getattr(quadgrasp, n) for n in TYPE_NAMES)

# Base channel name -> the one message type published on it.
CHANNELS = {
    "QG_OBJECT_LOAD": quadgrasp.object_load,
    "QG_OBJECT_STATUS": quadgrasp.object_status,
    "QG_PLAN_REQUEST": quadgrasp.plan_request,
    "QG_GRASP_PLAN": quadgrasp.grasp_plan,
    "QG_SNAPSHOT_REQUEST": quadgrasp.snapshot_request,
    "QG_SNAPSHOT": quadgrasp.snapshot,
    "QG_EXECUTE_REQUEST": quadgrasp.execute_request,
    "QG_EXECUTE_STATUS": quadgrasp.execute_status,
    "QG_TRIAL_RESULT": quadgrasp.trial_result,
    "QG_ARM_STATE": quadgrasp.arm_state,
    "QG_HEARTBEAT": quadgrasp.heartbeat,
}

_UPPER_SNAKE = re.compile(r"^[A-Z0-9_]*$")


def channel(base, prefix=None, suffix=None):
    """prefix + base + suffix; None takes QG_CHANNEL_PREFIX / QG_CHANNEL_SUFFIX from the
    environment. Raises ValueError for characters outside [A-Z0-9_]."""
    if prefix is None:
        prefix = os.environ.get("QG_CHANNEL_PREFIX", "")
    if suffix is None:
        suffix = os.environ.get("QG_CHANNEL_SUFFIX", "")
    name = prefix + base + suffix
    if not _UPPER_SNAKE.match(name):
        raise ValueError(f"channel name {name!r} is not UPPER_SNAKE ([A-Z0-9_])")
    return name


_PRIMITIVES = {"int8_t", "int16_t", "int32_t", "int64_t", "float", "double",
               "string", "boolean", "byte"}


def _check(msg, path):
    """Array lengths must match their dimension fields (the generated decoder reads short
    byte arrays and strings without noticing)."""
    for name, tname, dims in zip(msg.__slots__, msg.__typenames__, msg.__dimensions__):
        value = getattr(msg, name)
        where = f"{path}.{name}"
        if dims:
            _check_dims(msg, value, tname, dims, where)
        elif tname not in _PRIMITIVES:
            _check(value, where)


def _check_dims(msg, value, tname, dims, where):
    d = dims[0]
    n = getattr(msg, d) if isinstance(d, str) else d
    if n < 0 or len(value) != n:
        raise ValueError(f"{where}: length {len(value)} does not match its size field ({n})")
    if len(dims) > 1:
        for i, v in enumerate(value):
            _check_dims(msg, v, tname, dims[1:], f"{where}[{i}]")
    elif tname not in _PRIMITIVES:
        for i, v in enumerate(value):
            _check(v, f"{where}[{i}]")


def decode(cls, data):
    """Decode `data` as `cls`, strictly: a wrong fingerprint, truncation, trailing bytes,
    inconsistent sizes or a non-canonical encoding all raise ValueError (the generated decode
    raises struct.error on some truncations and silently accepts others: a cut-off last
    string or byte array)."""
    data = bytes(data)
    buf = BytesIO(data)
    try:
        msg = cls.decode(buf)
    except ValueError as e:
        raise ValueError(f"{cls.__name__}: {e} (wrong type or fingerprint)") from e
    except (struct.error, IndexError, TypeError, MemoryError, OverflowError) as e:
        raise ValueError(f"{cls.__name__}: truncated or malformed message ({e})") from e
    if buf.tell() != len(data):
        raise ValueError(f"{cls.__name__}: truncated or malformed message "
                         f"({len(data)} bytes, {buf.tell()} used)")
    _check(msg, cls.__name__)
    # a cut-off last string decodes shorter without an error; re-encoding shows it (and any
    # other non-canonical encoding: booleans other than 0/1, invalid UTF-8)
    if msg.encode() != data:
        raise ValueError(f"{cls.__name__}: truncated or malformed message (does not re-encode to its bytes)")
    return msg


def read_request_prefix(data):
    """The common prefix of every request (utime, request_id, sender, target) read from raw
    bytes without trusting the rest, as qgbus::read_request_prefix in C++: a responder that
    cannot decode a request can still echo request_id and sender in its error reply. Returns
    a dict with what could be read (request_id and sender at least), or None."""
    data = bytes(data)
    if len(data) < 16:
        return None
    out = {"fingerprint": struct.unpack(">Q", data[:8])[0], "utime": struct.unpack(">q", data[8:16])[0]}
    pos = 16
    for field in ("request_id", "sender", "target"):
        if pos + 4 > len(data):
            break
        n = struct.unpack(">I", data[pos:pos + 4])[0]
        if n < 1 or n > 4096 or pos + 4 + n > len(data) or data[pos + 4 + n - 1] != 0:
            break
        try:
            out[field] = data[pos + 4:pos + 4 + n - 1].decode("utf-8")
        except UnicodeDecodeError:
            break
        pos += 4 + n
    return out if "sender" in out else None


def fingerprint(cls):
    """The type's 64-bit fingerprint as an unsigned int."""
    return struct.unpack(">Q", cls._get_packed_fingerprint())[0]


def types_hash():
    """XOR of the fingerprints of every quadgrasp type, as a signed int64 (heartbeat.types_hash)."""
    h = 0
    for cls in TYPES:
        h ^= fingerprint(cls)
    return struct.unpack(">q", struct.pack(">Q", h))[0]


def status_name(code):
    for name in dir(quadgrasp.status):
        if (name == "OK" or name.startswith("ERROR_")) and getattr(quadgrasp.status, name) == code:
            return name
    return "UNKNOWN"


def net_interfaces():
    """Names of the network interfaces of this process's network namespace."""
    with open("/proc/self/net/dev") as f:
        return [line.split(":", 1)[0].strip() for line in f.readlines()[2:] if ":" in line]


def in_private_bus():
    """True inside scripts/privbus: QG_PRIVBUS=1, the same network namespace it created, and
    no interface but lo (so multicast cannot leave the machine)."""
    if os.environ.get("QG_PRIVBUS") != "1":
        return False
    try:
        if os.readlink("/proc/self/ns/net") != os.environ.get("QG_PRIVBUS_NETNS"):
            return False
        return net_interfaces() == ["lo"]
    except OSError:
        return False
