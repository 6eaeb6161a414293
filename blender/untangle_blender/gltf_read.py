# The little of a .glb that the add-on reads back: node names and the rotation keys of one
# animation, as stored (float accessors, which both Blender's exporter and untangle write).
# Plain Python (struct, json): no numpy, which Debian's Blender does not pull in.
import json
import struct

_GLB_MAGIC = 0x46546C67
_JSON_CHUNK = 0x4E4F534A
_BIN_CHUNK = 0x004E4942
_FLOAT = 5126
_WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}


class GltfError(Exception):
    """A file this reader cannot use; the message names the file and the glTF object."""


def _chunks(path, data):
    if len(data) < 20:
        raise GltfError(f"{path}: not a .glb file (shorter than its header)")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != _GLB_MAGIC or version != 2 or length > len(data):
        raise GltfError(f"{path}: not a glTF 2.0 .glb file")
    document, binary, offset = None, b"", 12
    while offset + 8 <= length:
        size, kind = struct.unpack_from("<II", data, offset)
        body = data[offset + 8:offset + 8 + size]
        if kind == _JSON_CHUNK and document is None:
            try:
                document = json.loads(body.decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as e:
                raise GltfError(f"{path}: the JSON chunk is not valid JSON ({e})") from None
            if not isinstance(document, dict):
                raise GltfError(f"{path}: the JSON chunk is not an object")
        elif kind == _BIN_CHUNK and not binary:
            binary = body
        offset += 8 + size + (-size % 4)
    if document is None:
        raise GltfError(f"{path}: the .glb has no JSON chunk")
    return document, binary


def _floats(path, document, binary, index):
    """The values of accessor `index` as a list of tuples (one per element)."""
    try:
        accessor = document["accessors"][index]
        if accessor.get("sparse") or accessor["componentType"] != _FLOAT or accessor["type"] not in _WIDTH:
            raise GltfError(f"{path}: accessors[{index}]: only dense float SCALAR/VEC3/VEC4 accessors are read here")
        width, count = _WIDTH[accessor["type"]], accessor["count"]
        view = document["bufferViews"][accessor["bufferView"]]
        if view.get("buffer", 0) != 0:
            raise GltfError(f"{path}: bufferViews[{accessor['bufferView']}]: not in the .glb's own buffer")
        start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
        stride = view.get("byteStride", 4 * width)
        end = start + stride * (count - 1) + 4 * width if count else start
        if end > view.get("byteOffset", 0) + view["byteLength"] or end > len(binary):
            raise GltfError(f"{path}: accessors[{index}]: reaches past its buffer view")
        return [struct.unpack_from(f"<{width}f", binary, start + i * stride) for i in range(count)]
    except (KeyError, IndexError, TypeError) as e:
        raise GltfError(f"{path}: accessors[{index}]: malformed ({e!r})") from None


def _read(path):
    with open(path, "rb") as f:
        return _chunks(path, f.read())


def mesh_count(path):
    """How many nodes of the file carry a mesh."""
    document, _ = _read(path)
    nodes = document.get("nodes", [])
    return sum(1 for n in nodes if isinstance(n, dict) and "mesh" in n) if isinstance(nodes, list) else 0


def rotation_keys(path, animation=0):
    """{node name: (interpolation, [time], [(x, y, z, w)])} for every rotation channel of
    animations[animation]; CUBICSPLINE values are the keys' own values (tangents dropped)."""
    try:
        return _rotation_keys(path, *_read(path), animation)
    except (KeyError, IndexError, TypeError, AttributeError) as e:
        raise GltfError(f"{path}: animations[{animation}]: malformed ({e!r})") from None


def _rotation_keys(path, document, binary, animation):
    animations = document.get("animations", [])
    if animation >= len(animations):
        raise GltfError(f"{path}: animations[{animation}]: the file has {len(animations)} animations")
    nodes = document.get("nodes", [])
    out = {}
    for c, channel in enumerate(animations[animation].get("channels", [])):
        target = channel.get("target", {})
        if target.get("path") != "rotation" or "node" not in target:
            continue
        node = target["node"]
        if not 0 <= node < len(nodes):
            raise GltfError(f"{path}: animations[{animation}].channels[{c}]: node {node} does not exist")
        sampler = animations[animation]["samplers"][channel["sampler"]]
        interpolation = sampler.get("interpolation", "LINEAR")
        times = [t[0] for t in _floats(path, document, binary, sampler["input"])]
        values = _floats(path, document, binary, sampler["output"])
        if interpolation == "CUBICSPLINE":
            values = values[1::3]
        if any(len(v) != 4 for v in values):
            raise GltfError(f"{path}: animations[{animation}].channels[{c}]: rotations are not VEC4")
        if len(values) != len(times):
            raise GltfError(f"{path}: animations[{animation}].samplers[{channel['sampler']}]: {len(times)} times, {len(values)} values")
        out[nodes[node].get("name", f"nodes[{node}]")] = (interpolation, times, values)
    return out
