"""The YAML reader of scene files: PyYAML's safe loader, strict where a scene needs it.

:func:`scene_loader` returns a :class:`yaml.SafeLoader` subclass that

- refuses a mapping key given twice (``obstacles:`` twice would silently keep only
  the second list; merge keys ``<<`` are not duplicates);
- reads YAML 1.2 floats (``5e-2``, ``1E3``, ``.5``) as numbers, where PyYAML's YAML 1.1
  rules need a dot and read ``5e-2`` as a string;
- refuses nesting deeper than :data:`MAX_DEPTH` and more than :data:`MAX_NODES` nodes
  (aliases counted at each use), so deep or alias-inflated files are refused cheaply,
  before any obstacle is built and without a RecursionError.
"""

from __future__ import annotations

import functools
import re

__all__ = ["MAX_DEPTH", "MAX_NODES", "scene_loader"]

#: Deepest YAML nesting read (a scene needs four levels).
MAX_DEPTH = 32
#: Most YAML nodes (aliases counted each time they are used) read from one scene file.
MAX_NODES = 200_000

#: YAML 1.2 floats (``5e-2``, ``1E3``, ``.5``): PyYAML's YAML 1.1 resolver needs a dot.
_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""",
    re.X,
)


@functools.cache
def scene_loader():  # -> type[yaml.SafeLoader]
    """PyYAML's safe loader, strict: duplicate keys, YAML 1.2 floats, depth and size bounds."""
    import yaml

    class SceneLoader(yaml.SafeLoader):
        """Safe loader that refuses what a scene file never needs (see the module docstring)."""

        def __init__(self, stream: str) -> None:
            super().__init__(stream)
            self._depth = 0
            self._nodes = 0

        def compose_node(self, parent, index):  # type: ignore[no-untyped-def]
            self._nodes += 1
            if self._nodes > MAX_NODES:
                raise yaml.YAMLError(f"more than {MAX_NODES:,} YAML nodes and aliases")
            self._depth += 1
            try:
                if self._depth > MAX_DEPTH:
                    raise yaml.YAMLError(f"nested deeper than {MAX_DEPTH} levels")
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        def construct_mapping(self, node, deep=False):  # type: ignore[no-untyped-def]
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    fresh = key not in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: the base class says so
                    continue
                if not fresh:
                    mark = key_node.start_mark
                    raise yaml.YAMLError(
                        f"key {key!r} given twice (line {mark.line + 1}); each key once"
                    )
            return super().construct_mapping(node, deep=deep)

    SceneLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
    return SceneLoader
