"""Records the fingerprints of every model (``fingerprint.py``) into ``fingerprints.json``:
``python tests/fingerprints/record.py [family ...]`` (default: every family)."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.fingerprints.fingerprint import FAMILIES, RECORDED, family_fingerprints, machine


def main(families: list[str]) -> None:
    recorded = json.loads(RECORDED.read_text()) if RECORDED.exists() else {"machine": machine(), "families": {}}
    if recorded["machine"] != machine():
        recorded = {"machine": machine(), "families": {}}  # hashes of another torch or CPU do not mix with these
    for family in families or list(FAMILIES):
        with tempfile.TemporaryDirectory() as d:
            recorded["families"][family] = family_fingerprints(family, Path(d))
        print(f"{family}: {len(recorded['families'][family])} models", flush=True)
    RECORDED.write_text(json.dumps(recorded, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
