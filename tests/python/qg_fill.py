"""Generic helpers for the message tests: fill any generated quadgrasp type with distinct
non-default values (driven by the type's own __slots__/__typenames__/__dimensions__, so a new
field is covered automatically), flatten a message to plain Python values, and check that every
leaf of a message differs from its default."""
import itertools

import quadgrasp

INTS = {"int8_t": (1, 100), "int16_t": (1, 30000), "int32_t": (70000, 1 << 30),
        "int64_t": (1 << 40, 1 << 62)}
PRIMITIVES = set(INTS) | {"float", "double", "string", "boolean", "byte"}


def struct_class(typename):
    """quadgrasp.X -> the generated class (None for primitives)."""
    if typename in PRIMITIVES:
        return None
    pkg, _, name = typename.rpartition(".")
    assert pkg == "quadgrasp", typename
    return getattr(quadgrasp, name)


def size_fields(cls):
    return {d for dims in cls.__dimensions__ if dims for d in dims if isinstance(d, str)}


class Counter:
    def __init__(self, seed):
        self._it = itertools.count(seed * 1000 + 1)

    def __call__(self):
        return next(self._it)


def _scalar(typename, c, name):
    k = c()
    if typename in INTS:
        lo, hi = INTS[typename]
        return lo + k % (hi - lo)
    if typename in ("double", "float"):
        return 0.25 + 0.5 * k  # exactly representable in float32 too
    if typename == "string":
        return f"{name}-{k}-\u00e9"
    if typename == "boolean":
        return True
    if typename == "byte":
        return k % 255 + 1
    return _fill(struct_class(typename), c)


def _array(typename, dims, c, name):
    n = dims[0]
    if len(dims) == 1 and typename == "byte":
        return bytes((c() % 255) + 1 for _ in range(n))
    if len(dims) == 1:
        return [_scalar(typename, c, name) for _ in range(n)]
    return [_array(typename, dims[1:], c, name) for _ in range(n)]


def _fill(cls, c):
    m = cls()
    sizes = {name: 2 + c() % 3 for name in size_fields(cls)}  # 2..4 elements
    for name, t, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if name in sizes:
            setattr(m, name, sizes[name])
        elif dims:
            setattr(m, name, _array(t, [sizes[d] if isinstance(d, str) else d for d in dims], c, name))
        else:
            setattr(m, name, _scalar(t, c, name))
    return m


def fill(cls, seed=1):
    """A `cls` message with every field non-default and consistent sizes."""
    return _fill(cls, Counter(seed))


def plain(value):
    """Message -> nested dict/list of plain values (tuples become lists)."""
    if hasattr(value, "__slots__"):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def default_leaves(msg, path=None):
    """Paths of the leaves of msg that still hold their default value (0, "", False, empty)."""
    path = path or type(msg).__name__
    out = []
    for name, t, dims in zip(msg.__slots__, msg.__typenames__, msg.__dimensions__):
        v = getattr(msg, name)
        where = f"{path}.{name}"
        if dims:
            out += _default_in_array(v, t, where)
        elif struct_class(t) is not None:
            out += default_leaves(v, where)
        elif not v:
            out.append(where)
    return out


def _default_in_array(v, t, where):
    if len(v) == 0:
        return [where + " (empty)"]
    out = []
    for i, x in enumerate(v):
        if isinstance(x, (list, tuple)):
            out += _default_in_array(x, t, f"{where}[{i}]")
        elif struct_class(t) is not None:
            out += default_leaves(x, f"{where}[{i}]")
        elif not x:
            out.append(f"{where}[{i}]")
    return out
