"""Labels to USD prim names: valid identifiers, unique among siblings.

A label is kept verbatim in `semantic:label`; the prim name is derived from it:
non-identifier characters become `_`, a leading digit gets a `_` prefix, and labels
that occur more than once among siblings are numbered from 1 (`chair_1`, `chair_2`),
while a label that occurs once keeps its bare name (`study_area`). Names that would
clash with an existing sibling are numbered on until free.
"""

from __future__ import annotations

import re
import unicodedata
from collections import Counter
from collections.abc import Iterable, Sequence

_NON_IDENT = re.compile(r"[^A-Za-z0-9_]+")


def identifier(label: str) -> str:
    """A valid USD identifier for `label` (ASCII letters, digits and `_`, not starting
    with a digit). Never empty."""
    ascii_label = unicodedata.normalize("NFKD", label).encode("ascii", "ignore").decode()
    name = _NON_IDENT.sub("_", ascii_label).strip("_")
    name = re.sub(r"__+", "_", name)
    if not name:
        name = "node"
    if name[0].isdigit():
        name = "_" + name
    return name


def sibling_names(labels: Sequence[str], taken: Iterable[str] = ()) -> list[str]:
    """Names for siblings carrying `labels`, in order, unique among themselves and
    distinct from `taken` (names already used under the same parent)."""
    used = set(taken)
    bases = [identifier(label) for label in labels]
    counts = Counter(bases)
    next_index: dict[str, int] = {}
    names = []
    for base in bases:
        if counts[base] == 1 and base not in used:
            name = base
        else:
            i = next_index.get(base, 1)
            while f"{base}_{i}" in used:
                i += 1
            name = f"{base}_{i}"
            next_index[base] = i + 1
        used.add(name)
        names.append(name)
    return names


def unique_name(label: str, taken: Iterable[str]) -> str:
    """One name for `label`, distinct from `taken`."""
    return sibling_names([label], taken)[0]
