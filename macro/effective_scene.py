"""The effective scene of a run: the scene as it ran, every default filled in, the
``--set`` overrides applied and every path absolute, as TOML (``effective_scene.toml``
beside the report). ``cfpeek run`` on it runs the same scene again, with the same cache
keys. Units: the scene's own (:mod:`macro.scene`).
"""

from __future__ import annotations

import copy
from pathlib import Path

from micro.io import atomic_path

from .scene import SCHEMA, dump_toml

__all__ = ["EFFECTIVE_SCENE", "effective_scene_toml", "write_effective_scene"]

#: The file name of the effective scene, written beside the report.
EFFECTIVE_SCENE = "effective_scene.toml"


def _absolute_paths(data: dict, schema: dict) -> dict:
    """``data`` without None values (absent keys take the same defaults) and with every
    file path absolute, so the scene runs the same from any folder."""
    out = {}
    for k, v in data.items():
        spec = schema.get(k)
        if v is None:
            continue
        if isinstance(v, dict) and isinstance(spec, dict):
            out[k] = _absolute_paths(v, spec)
            continue
        kind = spec[0] if isinstance(spec, tuple) else None
        if kind is not None and "path" in kind:
            v = [str(Path(p).resolve()) for p in v] if isinstance(v, list) else str(Path(v).resolve())
        out[k] = v
    if "source" in out and "sigma" in out and out["source"] not in ("rve", "shipped"):  # [table] source: a file
        out["source"] = str(Path(out["source"]).resolve())
    return out


def effective_scene_toml(scene) -> str:
    """The scene as it ran, as TOML: every default filled in, the overrides applied and
    every path absolute; ``cfpeek run`` on it runs the same scene (same cache keys)."""
    data = _absolute_paths(copy.deepcopy(scene.data), SCHEMA)
    sets = getattr(scene, "overrides", ()) or ()
    head = [f"# The effective scene of a cfpeek run: {scene.source}"
            + (" with " + " ".join(f"--set '{s}'" for s in sets) if sets else "") + ".",
            "# Every default filled in, every path absolute. `cfpeek run THIS_FILE` runs the same scene again."]
    return "\n".join(head) + "\n" + dump_toml(data)


def write_effective_scene(scene, out_dir) -> Path:
    """Write :func:`effective_scene_toml` to ``out_dir/effective_scene.toml``
    (atomically) and return its path."""
    path = Path(out_dir) / EFFECTIVE_SCENE
    with atomic_path(path) as tmp:
        tmp.write_text(effective_scene_toml(scene))
    return path
