"""Arrow columns laid out exactly as Hugging Face ``datasets`` writes them, without importing it.

``datasets`` stores a table's features as JSON under the schema metadata key ``huggingface``
(``{"info": {"features": {...}}}``) and encodes them as

- ``Value(dtype)``: a plain column of that type;
- ``List(Value(dtype), length=n)``: ``fixed_size_list<dtype>[n]``;
- ``Array2D`` .. ``Array5D`` ``(shape, dtype)``: nested variable lists (one level per axis) marked with
  the Arrow extension ``datasets.features.features.ArrayNDExtensionType`` through the field metadata
  ``ARROW:extension:name`` / ``ARROW:extension:metadata`` (``[shape, dtype]``).

A file written from these columns reads back through ``datasets`` (and LeRobot, which loads its
data files with ``datasets``) with the declared features, and through plain pyarrow as lists.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

HF_METADATA_KEY = "huggingface"
EXTENSION_NAME = "ARROW:extension:name"
EXTENSION_METADATA = "ARROW:extension:metadata"
ARRAY_FEATURES = {2: "Array2D", 3: "Array3D", 4: "Array4D", 5: "Array5D"}


@dataclass(frozen=True)
class Column:
    """One column: its name, numpy dtype and per-row shape (``()`` for a scalar, or a string)."""

    name: str
    dtype: str
    shape: tuple[int, ...] = ()

    @property
    def feature(self) -> dict[str, Any]:
        """This column as an entry of ``datasets.Features.to_dict()``."""
        value = {"dtype": "string" if self.dtype == "string" else self.dtype, "_type": "Value"}
        if not self.shape:
            return value
        if len(self.shape) == 1:
            return {"feature": value, "length": self.shape[0], "_type": "List"}
        return {"shape": list(self.shape), "dtype": self.dtype, "_type": ARRAY_FEATURES[len(self.shape)]}

    @property
    def field(self) -> pa.Field:
        """The Arrow field ``datasets`` writes for this column."""
        if self.dtype == "string":
            return pa.field(self.name, pa.string())
        value = pa.from_numpy_dtype(np.dtype(self.dtype))
        if not self.shape:
            return pa.field(self.name, value)
        if len(self.shape) == 1:
            return pa.field(self.name, pa.list_(value, self.shape[0]))
        storage = value
        for _ in self.shape:
            storage = pa.list_(storage)
        extension = f"datasets.features.features.{ARRAY_FEATURES[len(self.shape)]}ExtensionType"
        return pa.field(
            self.name,
            storage,
            metadata={
                EXTENSION_NAME: extension,
                EXTENSION_METADATA: json.dumps([list(self.shape), self.dtype]),
            },
        )

    def array(self, values: np.ndarray | list[str]) -> pa.Array:
        """An Arrow array of this column from rows ``values`` (n, *shape) (zero-copy for numbers)."""
        if self.dtype == "string":
            return pa.array(values, pa.string())
        flat = np.ascontiguousarray(values, dtype=self.dtype)
        if flat.shape[1:] != self.shape:
            raise ValueError(f"column {self.name}: rows of shape {flat.shape[1:]}, expected {self.shape}")
        array = pa.array(flat.reshape(-1))
        if len(self.shape) == 1:
            return pa.FixedSizeListArray.from_arrays(array, self.shape[0])
        count = flat.size
        for width in reversed(self.shape):
            count //= width
            array = pa.ListArray.from_arrays(
                pa.array(np.arange(0, (count + 1) * width, width, dtype=np.int32)), array
            )
        return array

    @property
    def row_bytes(self) -> int:
        """Bytes of one row in Arrow memory: values plus the list offsets of every inner axis."""
        if self.dtype == "string":
            return 16
        values = int(np.prod(self.shape, dtype=np.int64)) * np.dtype(self.dtype).itemsize
        lists = (
            sum(int(np.prod(self.shape[:axis], dtype=np.int64)) for axis in range(len(self.shape)))
            if len(self.shape) > 1
            else 0
        )
        return values + 4 * lists  # one int32 offset per list: 1 + 47 of them for a (47, 720) row


def schema(columns: list[Column]) -> pa.Schema:
    """The Arrow schema of ``columns`` with their features under the ``huggingface`` metadata key."""
    features = {c.name: c.feature for c in columns}
    return pa.schema(
        [c.field for c in columns], metadata={HF_METADATA_KEY: json.dumps({"info": {"features": features}})}
    )


def table(columns: list[Column], values: dict[str, Any], table_schema: pa.Schema) -> pa.Table:
    """A table of ``columns`` from rows ``values`` (column name -> (n, *shape) array or list of str)."""
    return pa.Table.from_arrays([c.array(values[c.name]) for c in columns], schema=table_schema)
