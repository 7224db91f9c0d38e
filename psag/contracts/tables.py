"""Versioned Parquet tables: an explicit pyarrow schema per table, checked on write and on read.

The schema's name and version travel in the file's metadata (`psag.table`, `psag.version`); a
reader refuses a file of another table or version, a missing, extra or mistyped column, a null in
a required column and a value outside a column's allowed set, naming the file and the column.
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from .atomic import atomic_path
from .errors import ContractError

TABLE_KEY = b"psag.table"
VERSION_KEY = b"psag.version"


@dataclasses.dataclass(frozen=True)
class TableContract:
    name: str
    version: int
    fields: tuple[pa.Field, ...]
    allowed: Mapping[str, frozenset[str]] = dataclasses.field(default_factory=dict)
    # semantic checks: fn(table) -> error message or None
    checks: tuple[Callable[[pa.Table], str | None], ...] = ()

    @property
    def schema(self) -> pa.Schema:
        return pa.schema(list(self.fields), metadata={TABLE_KEY: self.name.encode(),
                                                      VERSION_KEY: str(self.version).encode()})

    @property
    def label(self) -> str:
        return f"{self.name} v{self.version}"

    def reads(self, version: str | None) -> bool:
        """Whether this contract reads files of schema `version` (an upgrading one: older ones too)."""
        return version == str(self.version)

    def build(self, data: pa.Table | Mapping[str, Sequence] | Sequence[Mapping[str, Any]],
              source: str = "<data>") -> pa.Table:
        """A table of this schema from a pyarrow table, a column mapping or a list of row dicts."""
        if isinstance(data, pa.Table):
            self._check_columns(data.schema, source, exact_types=False)
            try:
                table = data.select([f.name for f in self.fields]).cast(self.schema)
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as exc:
                raise ContractError(f"{source}: cannot cast to {self.label}: {exc}") from None
        else:
            rows = isinstance(data, Sequence)
            if not rows:
                extra = sorted(set(data) - {f.name for f in self.fields})
                if extra:
                    raise ContractError(f"{source}: column {extra[0]!r} is not in {self.label}")
            try:
                table = (pa.Table.from_pylist(list(data), schema=self.schema) if rows
                         else pa.Table.from_pydict({f.name: _column(data, f, source) for f in self.fields},
                                                   schema=self.schema))
            except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError) as exc:
                raise ContractError(f"{source}: rows do not fit {self.label}: {exc}") from None
        return self.validate(table, source)

    def validate(self, table: pa.Table, source: str) -> pa.Table:
        self._check_columns(table.schema, source, exact_types=True)
        for field in self.fields:
            col = table.column(field.name)
            if not field.nullable and col.null_count:
                raise ContractError(f"{source}: column {field.name!r} ({self.label}) has "
                                    f"{col.null_count} null values; it is required")
            if field.name in self.allowed:
                bad = set(pc.unique(col.drop_null()).to_pylist()) - self.allowed[field.name]
                if bad:
                    raise ContractError(f"{source}: column {field.name!r} has values {sorted(bad)} "
                                        f"outside {sorted(self.allowed[field.name])}")
        for check in self.checks:
            problem = check(table)
            if problem:
                raise ContractError(f"{source} ({self.label}): {problem}")
        return table

    def _check_columns(self, schema: pa.Schema, source: str, exact_types: bool) -> None:
        names = set(schema.names)
        for field in self.fields:
            if field.name not in names:
                raise ContractError(f"{source}: missing column {field.name!r} ({self.label})")
            got = schema.field(field.name).type
            if exact_types and got != field.type:
                raise ContractError(f"{source}: column {field.name!r} has type {got}, "
                                    f"expected {field.type} ({self.label})")
        if exact_types:
            extra = sorted(names - {f.name for f in self.fields})
            if extra:
                raise ContractError(f"{source}: unexpected column {extra[0]!r} ({self.label})")

    def write(self, data, path: str | os.PathLike) -> pathlib.Path:
        """Validate and write atomically; the file keeps the table's name and version."""
        path = pathlib.Path(path)
        table = self.build(data, str(path)).replace_schema_metadata(self.schema.metadata)
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        return path

    def read(self, path: str | os.PathLike) -> pa.Table:
        """The table at `path`, validated against this contract."""
        path = pathlib.Path(path)
        if not path.is_file():
            raise ContractError(f"{path}: no such file ({self.label} expected)")
        try:
            schema = pq.read_schema(path)
        except (pa.ArrowInvalid, OSError) as exc:
            raise ContractError(f"{path}: not a Parquet file ({exc})") from None
        meta = schema.metadata or {}
        name, version = meta.get(TABLE_KEY, b"").decode(), meta.get(VERSION_KEY, b"").decode()
        if name != self.name:
            raise ContractError(f"{path}: holds table {name or '<unlabelled>'!r}, expected {self.name!r}")
        if version != str(self.version):
            raise ContractError(f"{path}: {self.name} schema version {version or '<none>'}, "
                                f"this code reads version {self.version}")
        self._check_columns(schema, str(path), exact_types=True)
        try:
            table = pq.read_table(path)
        except (pa.ArrowException, OSError) as exc:  # a damaged page: Arrow's message names no file
            raise ContractError(f"{path}: unreadable {self.label} data ({exc})") from None
        return self.validate(table, str(path))


def _column(data: Mapping[str, Sequence], field: pa.Field, source: str):
    if field.name in data:
        values = data[field.name]
        return list(values) if isinstance(values, np.ndarray) and values.ndim > 1 else values
    if field.nullable:
        lengths = {len(v) for v in data.values()}
        return [None] * (lengths.pop() if lengths else 0)
    raise ContractError(f"{source}: missing column {field.name!r}")
