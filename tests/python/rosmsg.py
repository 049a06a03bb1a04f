"""Cyclone DDS Python types built from ROS 2 `.msg` files, as rosidl maps them to DDS.

The suite's own interfaces (`msgs/agree_msgs/msg`, `msgs/interfaces/*/msg`) are read as text, so
this peer decodes every message the suite publishes without sharing any of its Rust code.
Only what the suite's files use is mapped: primitive types, strings, nested messages,
unbounded, bounded and fixed arrays. Constants and default values are not fields.
"""
import dataclasses
import pathlib
import types

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import (array, float32, float64, int8, int16, int32, int64, sequence,
                                  uint8, uint16, uint32, uint64)

PRIMITIVES = {
    "bool": bool, "byte": uint8, "char": uint8, "uint8": uint8, "int8": int8,
    "uint16": uint16, "int16": int16, "uint32": uint32, "int32": int32,
    "uint64": uint64, "int64": int64, "float32": float32, "float64": float64,
    "string": str, "wstring": str,
}

# rmw_dds_common's discovery message, which the suite does not define in `.msg` files (the Gid's
# length is the Types' own: 16 bytes since Iron, 24 in Humble).
INLINE = {
    "rmw_dds_common/Gid": "uint8[16] data",
    "rmw_dds_common/NodeEntitiesInfo":
        "string<=256 node_namespace\nstring<=256 node_name\nGid[] reader_gid_seq\n"
        "Gid[] writer_gid_seq",
    "rmw_dds_common/ParticipantEntitiesInfo": "Gid gid\nNodeEntitiesInfo[] node_entities_info_seq",
}


class Types:
    """`pkg/Name` -> Cyclone type, looked up in `roots` (directories holding `<pkg>/msg/`)."""

    def __init__(self, roots, gid_bytes=16):
        """`gid_bytes`: rmw_dds_common's Gid length, 16 (Iron and later) or 24 (Humble)."""
        self.roots = [pathlib.Path(r) for r in roots]
        self.built = {}
        self.gid_bytes = gid_bytes

    def get(self, full: str):
        if full not in self.built:
            self.built[full] = self._build(full)
        return self.built[full]

    def _text(self, pkg: str, name: str) -> str:
        if f"{pkg}/{name}" == "rmw_dds_common/Gid":
            return f"uint8[{self.gid_bytes}] data"
        if f"{pkg}/{name}" in INLINE:
            return INLINE[f"{pkg}/{name}"]
        for root in self.roots:
            f = root / pkg / "msg" / f"{name}.msg"
            if f.is_file():
                return f.read_text()
        raise FileNotFoundError(f"{pkg}/msg/{name}.msg in none of {self.roots}")

    def _field_type(self, pkg: str, spec: str):
        base, _, dims = spec.partition("[")
        base = base.split("<=")[0]  # a bounded string is a string on the wire
        if base in PRIMITIVES:
            t = PRIMITIVES[base]
        elif "/" in base:
            t = self.get(base)
        else:
            t = self.get(f"{pkg}/{base}")  # a type of the same package
        if not dims:
            return t
        bound = dims.rstrip("]")
        if bound == "":
            return sequence[t]
        if bound.startswith("<="):
            return sequence[t, int(bound[2:])]
        return array[t, int(bound)]

    def _build(self, full: str):
        pkg, name = full.split("/")
        return self.struct(pkg, name, self._text(pkg, name), f"{pkg}::msg::dds_::{name}_")

    def struct(self, pkg: str, name: str, text: str, typename: str, before=None):
        """A type from `.msg` text under its DDS name; `before` = fields ahead of the text's
        (e.g. rmw_cyclonedds's request header)."""
        fields = dict(before or {})
        for raw in text.splitlines():
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            spec, rest = line.split(None, 1)
            field = rest.split()[0]
            # A constant, `type NAME=value` (or `NAME = value`); `<=` in `spec` is a bound.
            if "=" in field or rest[len(field):].lstrip().startswith("="):
                continue
            fields[field] = self._field_type(pkg, spec)
        cls = types.new_class(name, (IdlStruct,), {"typename": typename},
                              lambda ns: ns.update({"__annotations__": fields}))
        return dataclasses.dataclass(final(cls))

    def parts(self, pkg: str, interface: str, name: str):
        """The `---`-separated parts of `<pkg>/<interface>/<name>.<interface>` as text."""
        for root in self.roots:
            f = root / pkg / interface / f"{name}.{interface}"
            if f.is_file():
                text, out = f.read_text(), [[]]
                for line in text.splitlines():
                    if line.strip() == "---":
                        out.append([])
                    else:
                        out[-1].append(line)
                return ["\n".join(p) for p in out]
        raise FileNotFoundError(f"{pkg}/{interface}/{name}.{interface} in none of {self.roots}")
