"""A minimal glTF 2.0 binary (GLB) writer: one buffer, accessors appended to it."""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np

__all__ = ["GlbBuilder"]

_FLOAT, _USHORT, _UINT = 5126, 5123, 5125
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963


class GlbBuilder:
    """Collects the JSON document and the binary chunk; `to_bytes` lays out the GLB."""

    def __init__(self) -> None:
        self.doc: dict[str, Any] = {
            "asset": {"version": "2.0", "generator": "skitter export"},
            "scene": 0,
            "scenes": [{"nodes": []}],
            "nodes": [],
            "meshes": [],
            "materials": [],
            "accessors": [],
            "bufferViews": [],
            "buffers": [],
        }
        self._chunks: list[bytes] = []
        self._length = 0
        self._materials: dict[tuple[float, ...], int] = {}

    def accessor(
        self,
        data: np.ndarray,
        width: int,
        target: int | None = None,
        bounds: bool = False,
        integer: bool = False,
    ) -> int:
        """Append `data` (N × width) as one accessor in its own buffer view; its index."""
        if integer:
            arr = np.ascontiguousarray(data, dtype=np.uint32 if data.max() > 65535 else np.uint16)
            component = _UINT if arr.dtype == np.uint32 else _USHORT
        else:
            arr = np.ascontiguousarray(data, dtype=np.float32)
            component = _FLOAT
        raw = arr.tobytes()
        view: dict[str, Any] = {"buffer": 0, "byteOffset": self._length, "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self._chunks.append(raw + b"\x00" * (-len(raw) % 4))
        self._length += len(raw) + (-len(raw) % 4)
        self.doc["bufferViews"].append(view)
        flat = arr.reshape(-1, width)
        acc: dict[str, Any] = {
            "bufferView": len(self.doc["bufferViews"]) - 1,
            "componentType": component,
            "count": len(flat),
            "type": _TYPES[width],
        }
        if bounds:
            acc["min"] = [float(v) for v in flat.min(0)]
            acc["max"] = [float(v) for v in flat.max(0)]
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def material(self, rgba: np.ndarray, double_sided: bool = False) -> int:
        key = (*(round(float(c), 4) for c in rgba), float(double_sided))
        if key not in self._materials:
            mat: dict[str, Any] = {
                "name": f"rgba_{len(self._materials)}",
                "pbrMetallicRoughness": {
                    "baseColorFactor": list(key[:4]),
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.8,
                },
            }
            if key[3] < 1.0:
                mat["alphaMode"] = "BLEND"
            if double_sided:
                mat["doubleSided"] = True
            self.doc["materials"].append(mat)
            self._materials[key] = len(self.doc["materials"]) - 1
        return self._materials[key]

    def node(self, node: dict[str, Any], parent: int | None = None) -> int:
        """Add a node, under `parent` or at the scene's top; its index."""
        self.doc["nodes"].append(node)
        i = len(self.doc["nodes"]) - 1
        if parent is None:
            self.doc["scenes"][0]["nodes"].append(i)
        else:
            self.doc["nodes"][parent].setdefault("children", []).append(i)
        return i

    def to_bytes(self) -> bytes:
        binary = b"".join(self._chunks)
        doc = dict(self.doc)
        doc["buffers"] = [{"byteLength": len(binary)}]
        doc = {k: v for k, v in doc.items() if v != []}
        text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)
        total = 12 + 8 + len(text) + 8 + len(binary)
        return b"".join(
            [
                struct.pack("<4sII", b"glTF", 2, total),
                struct.pack("<I4s", len(text), b"JSON"),
                text,
                struct.pack("<I4s", len(binary), b"BIN\x00"),
                binary,
            ]
        )
