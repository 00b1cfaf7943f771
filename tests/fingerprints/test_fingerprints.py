"""Every model computes what it computed when the fingerprints were recorded (``fingerprint.py``):
the same tiny fixed-seed protocol run gives the same hashes of its checkpoint's tensors, its
validation history and its test scores, bit for bit."""

from __future__ import annotations

import json

import pytest

from tests.fingerprints.fingerprint import FAMILIES, RECORDED, family_fingerprints, machine


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_model_computes_the_recorded_bits(family, tmp_path):
    recorded = json.loads(RECORDED.read_text())
    if recorded["machine"] != machine():
        pytest.skip(f"fingerprints recorded with {recorded['machine']}, this is {machine()}: float bits may differ")
    want = recorded["families"][family]
    got = family_fingerprints(family, tmp_path)
    assert sorted(got) == sorted(want), "the family's models changed: record the fingerprints anew"
    moved = {m: [k for k in want[m] if got[m][k] != want[m][k]] for m in want}
    moved = {m: keys for m, keys in moved.items() if keys}
    assert not moved, (
        f"these models compute other bits than recorded (the parts that differ): {moved}; 'tensors_named' alone means "
        "a state_dict key was renamed, not a value changed"
    )
