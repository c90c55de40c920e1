"""The scene stage: the typed scene model, its loading, and the numpy-only libraries that describe
what is in the laboratory (no renderer, nothing of a later stage).

- the model: :mod:`.config` gathers it in one import (its parts: :mod:`.fields`, :mod:`.objects`,
  :mod:`.lights`, :mod:`.intrinsics`, :mod:`.optics`, :mod:`.sensor`, :mod:`.blocks`, :mod:`.model`);
- reading and writing it: :mod:`.load` (scene files), :mod:`.yaml_io` (YAML), :mod:`.schema` (typed
  parsing with located errors);
- geometry: :mod:`.shapes` (mesh builders), :mod:`.geometry` (scene objects → world geometry);
- the projector's pattern library: :mod:`.patterns`.
"""
