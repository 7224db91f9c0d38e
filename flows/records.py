"""Reading a cached item's record without trusting it.

Prefect deserialises a result record with whatever serializer the record names (pickle included),
and its JSON decoder itself imports and calls what a `__class__` or `__exc_type__` key names. A
swapped or planted file in `.prefect/results` could so run code. The stage flows therefore read a
record here first, with the plain `json` module and no hooks: it must name exactly the JSON
serializer the item task writes with, and hold the record shape that task returns (flows/cached.py),
plain data only. Anything else is refused (RecordRefused, naming the file and the problem), and the
item recomputes, overwriting the file; only a record that passed is left for Prefect to read.
"""
from __future__ import annotations

import json
import os
import pathlib
from typing import Any

MAX_BYTES = 1 << 20  # a record holds paths, digests and a few facts: a few kB

# prefect.serializers.JSONSerializer() as it writes itself into a record (Prefect 3.x)
JSON_SERIALIZER = {
    "type": "json", "jsonlib": "json",
    "object_encoder": "prefect.serializers.prefect_json_object_encoder",
    "object_decoder": "prefect.serializers.prefect_json_object_decoder",
    "dumps_kwargs": {}, "loads_kwargs": {},
}
METADATA_KEYS = {"storage_key", "expiration", "serializer", "prefect_version", "storage_block_id"}
PAYLOAD_KEYS = {"item", "artifacts", "digests", "facts"}
DECODER_HOOKS = {"__class__", "__exc_type__"}  # keys Prefect's JSON decoder turns into imports and calls


class RecordRefused(ValueError):
    """A cached record that is not a plain JSON record of the item task."""


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict:
    keys = [k for k, _ in pairs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"duplicate key {next(k for k in keys if keys.count(k) > 1)!r}")
    return dict(pairs)


def _plain(value: Any, where: str) -> None:
    """Refuse a decoder hook key anywhere inside `value`."""
    if isinstance(value, dict):
        hooks = DECODER_HOOKS & set(value)
        if hooks:
            raise ValueError(f"{where} holds the decoder key {sorted(hooks)[0]!r}")
        for k, v in value.items():
            _plain(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _plain(v, f"{where}[{i}]")


def _strings(value: Any, where: str) -> None:
    if not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in value.items()):
        raise ValueError(f"{where} must map names to strings")


def read_record(path: str | os.PathLike) -> dict:
    """The payload of the cached record at `path` ({item, artifacts, digests, facts}), read as plain
    JSON; RecordRefused if it names another serializer or holds anything but that plain record."""
    path = pathlib.Path(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
        if len(raw) > MAX_BYTES:
            raise ValueError(f"larger than {MAX_BYTES} bytes")
        record = json.loads(raw, object_pairs_hook=_no_duplicates)
        if not isinstance(record, dict) or set(record) != {"metadata", "result"}:
            raise ValueError("not a result record (expected the keys metadata and result)")
        meta = record["metadata"]
        if not isinstance(meta, dict) or not set(meta) <= METADATA_KEYS:
            raise ValueError(f"metadata keys {sorted(meta) if isinstance(meta, dict) else meta!r} are not "
                             f"those of a result record")
        if meta.get("serializer") != JSON_SERIALIZER:
            named = meta.get("serializer")
            named = named.get("type") if isinstance(named, dict) else named
            raise ValueError(f"names serializer {named!r} (or changes its settings); only the fixed JSON "
                             "serializer is read")
        if meta.get("storage_block_id") is not None or meta.get("expiration") is not None:
            raise ValueError("names a storage block or an expiration; the item task sets neither")
        if not isinstance(record["result"], str):
            raise ValueError("result is not a JSON text")
        payload = json.loads(record["result"], object_pairs_hook=_no_duplicates)
        if not isinstance(payload, dict) or set(payload) != PAYLOAD_KEYS:
            raise ValueError(f"result keys are not {sorted(PAYLOAD_KEYS)}")
        if not isinstance(payload["item"], str) or not isinstance(payload["facts"], dict):
            raise ValueError("result item must be a string and facts a mapping")
        _strings(payload["artifacts"], "result artifacts")
        _strings(payload["digests"], "result digests")
        _plain(payload, "result")
    except OSError as exc:
        raise RecordRefused(f"cached record {path}: unreadable ({exc.strerror or exc})") from None
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise RecordRefused(f"cached record {path} refused: {exc}") from None
    return payload
