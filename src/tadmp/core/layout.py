"""Packed float vectors for compiled code, declared once by name.

A compiled kernel takes its constants and state as a few flat ``float64`` vectors instead of dozens
of arguments (numba's dispatch costs about 0.1 us per argument). :class:`Layout` declares what the
vectors hold, by name, and derives every slot:

- ``vector.scalar(name)`` gives the slot of a scalar. Scalars come first in their vector, so their
  slots are known when the declaring module is imported and compiled code reads them as constants.
- ``vector.block(name, size)`` declares an array block whose size may depend on the model's
  dimensions, e.g. ``("K", "n")`` for ``K * n`` values. It returns the block's index into the
  ``int64`` vector ``at``, which :meth:`Layout.build` fills with every block's start.
- ``layout.dim(name)`` declares a dimension and returns its index into ``at`` (compiled code reads
  the dimension from there).

Nothing is numbered by hand: a slot exists once its name is declared, and ``Packed.slice(vector,
name)`` is how Python code reaches it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Layout", "Packed", "Vector"]

Size = int | str | tuple[int | str, ...]


@dataclass(frozen=True)
class _Block:
    vector: str
    name: str
    size: tuple[int | str, ...]
    index: int  # into ``at``
    role: str


class Vector:
    """One packed vector of a :class:`Layout`; see the module docstring."""

    def __init__(self, layout: Layout, name: str) -> None:
        self._layout = layout
        self.name = name
        self.scalars: dict[str, int] = {}
        self.roles: dict[str, str] = {}

    def scalar(self, name: str, role: str = "state") -> int:
        """Declare a scalar; returns its slot. ``role`` tags it (e.g. ``state``, ``scratch``)."""
        self._check_new(name)
        self.scalars[name] = len(self.scalars)
        self.roles[name] = role
        return self.scalars[name]

    def block(self, name: str, size: Size, role: str = "state") -> int:
        """Declare an array block of ``size`` values (an int, a dimension's name, or a tuple whose
        product is the size); returns its index into ``at``."""
        self._check_new(name)
        parts = size if isinstance(size, tuple) else (size,)
        for part in parts:
            if isinstance(part, str) and part not in self._layout.dims:
                raise KeyError(f"unknown dimension {part!r}; declared: {list(self._layout.dims)}")
        self.roles[name] = role
        return self._layout.add_block(self.name, name, tuple(parts), role)

    def names(self, role: str | None = None) -> list[str]:
        """Scalars and blocks, in declaration order (only those of ``role`` if given)."""
        return [n for n, r in self.roles.items() if role is None or r == role]

    def _check_new(self, name: str) -> None:
        if name in self.roles:
            raise KeyError(f"{name!r} is declared twice in vector {self.name!r}")


class Layout:
    """A set of packed vectors sharing one offset vector ``at``."""

    def __init__(self) -> None:
        self.vectors: dict[str, Vector] = {}
        self.dims: dict[str, int] = {}  # name -> index into at
        self._blocks: list[_Block] = []
        self._n_at = 0

    def vector(self, name: str) -> Vector:
        self.vectors[name] = Vector(self, name)
        return self.vectors[name]

    def dim(self, name: str) -> int:
        """Declare a dimension; returns its index into ``at``."""
        if name in self.dims:
            raise KeyError(f"dimension {name!r} is declared twice")
        self.dims[name] = self._n_at
        self._n_at += 1
        return self.dims[name]

    def add_block(self, vector: str, name: str, size: tuple[int | str, ...], role: str) -> int:
        """Declare a block of ``vector`` (what :meth:`Vector.block` calls); returns its index
        into ``at``."""
        self._blocks.append(_Block(vector, name, size, self._n_at, role))
        self._n_at += 1
        return self._n_at - 1

    def build(self, **dims: int) -> Packed:
        """Sizes and offsets for these dimensions (every declared one, each >= 1)."""
        missing = sorted(set(self.dims) ^ set(dims))
        if missing:
            raise KeyError(f"dimensions {missing} missing or unknown; declared: {list(self.dims)}")
        at = np.zeros(self._n_at, dtype=np.int64)
        for name, i in self.dims.items():
            at[i] = int(dims[name])
        ends = {name: len(v.scalars) for name, v in self.vectors.items()}
        slices: dict[str, dict[str, slice]] = {name: {} for name in self.vectors}
        for name, v in self.vectors.items():
            for s, slot in v.scalars.items():
                slices[name][s] = slice(slot, slot + 1)
        for b in self._blocks:
            n = 1
            for part in b.size:
                n *= int(dims[part]) if isinstance(part, str) else int(part)
            start = ends[b.vector]
            at[b.index] = start
            slices[b.vector][b.name] = slice(start, start + n)
            ends[b.vector] = start + n
        return Packed(at, ends, slices)


class Packed:
    """A :class:`Layout` built for given dimensions: ``at``, each vector's size, every slice."""

    def __init__(
        self, at: NDArray[np.int64], sizes: Mapping[str, int], slices: dict[str, dict[str, slice]]
    ) -> None:
        self.at = at
        self.sizes = dict(sizes)
        self._slices = slices

    def zeros(self, vector: str) -> NDArray[np.float64]:
        return np.zeros(self.sizes[vector])

    def slice(self, vector: str, name: str) -> slice:
        """Where ``name`` lives in ``vector`` (a scalar is a slice of length 1)."""
        try:
            return self._slices[vector][name]
        except KeyError:
            raise KeyError(
                f"{name!r} is not in vector {vector!r}; it holds {list(self._slices[vector])}"
            ) from None
