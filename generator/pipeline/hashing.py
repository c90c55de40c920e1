"""The one way the pipeline hashes what a job depends on."""

from __future__ import annotations

import hashlib
import json


def sha256_text(text: str) -> str:
    """Hex sha256 of ``text`` in UTF-8."""
    return hashlib.sha256(text.encode()).hexdigest()


def digest(value) -> str:
    """Hex sha256 of plain data as canonical JSON (sorted keys; anything else by its str)."""
    return sha256_text(json.dumps(value, sort_keys=True, default=str))
