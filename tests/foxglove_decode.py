"""Foxglove's messages read back as the protobuf bytes a client receives (tests' helpers)."""

from __future__ import annotations

import functools
import json
import subprocess
from pathlib import Path

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

ROOT = Path(__file__).resolve().parents[1]
VALIDATOR = ROOT / "web" / "tests" / "foxglove" / "validate_file.mjs"


@functools.cache
def message_class(name: str, descriptor_set: bytes):
    """The protobuf class of ``name`` from the FileDescriptorSet a channel carries."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def decode(msg):
    """A Foxglove SDK message, encoded as sent and decoded from its own schema."""
    sc = type(msg).get_schema()
    return message_class(sc.name, sc.data).FromString(msg.encode())


def schema_problems(records: list[tuple[str, bytes, bytes]]) -> list[list[str]]:
    """Each (schema name, descriptor set, message bytes) judged by Foxglove's published schemas
    (web/tests/foxglove/validate_file.mjs): its problems, [] when valid."""
    lines = "".join(json.dumps({"schemaName": n, "schema": s.hex(), "data": d.hex()}) + "\n" for n, s, d in records)
    r = subprocess.run(["node", str(VALIDATOR)], input=lines, capture_output=True, text=True, timeout=60, check=True)
    return [json.loads(line) for line in r.stdout.splitlines()]
