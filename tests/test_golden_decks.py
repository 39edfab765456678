"""Every deck of the golden set renders byte for byte as kept in tests/data/golden/ (see
tests/golden_decks.py): a change to the code that renders decks changes no physics by accident."""

import difflib

from golden_decks import GOLDEN, decks


def test_decks_are_the_golden_ones():
    rendered = decks()
    kept = {p.name: p.read_bytes() for p in GOLDEN.glob("*.lmp")}
    assert len(kept) >= 40
    assert sorted(rendered) == sorted(kept)
    for name, data in rendered.items():
        if data != kept[name]:
            diff = "".join(difflib.unified_diff(kept[name].decode().splitlines(True), data.decode().splitlines(True),
                                                f"golden/{name}", "rendered", n=1))
            raise AssertionError(f"{name} differs from its golden deck:\n{diff[:3000]}")
