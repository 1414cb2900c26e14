"""Write the storage-room variants of the default apartment (issue 37, docs/coherence.md):
``python tools/storage_variants.py`` writes psl_repro/data/apartment-storage-{small,cabinet,door}.toml.

Each variant is the default apartment with one change of the start room of Figure 10 (its size,
a piece of furniture, the position of its door); everything else is the same text, so the
study varies the start room alone. tests/test_coherence.py checks the files are up to date.
"""

from __future__ import annotations

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "psl_repro" / "data"

#: name -> (one-line description, [(old text, new text), ...]) applied to apartment.toml
VARIANTS = {
    "small": ("the storage room 1 m narrower (east wall at x = -1.9; the boxes and the south shelf moved in)", [
        ('name = "apartment"', 'name = "apartment-storage-small"'),
        ("points = [[-4.2, 2.4], [-4.2, -1.8], [-0.9, -1.8], [-0.9, 0.6]]",
         "points = [[-4.2, 2.4], [-4.2, -1.8], [-1.9, -1.8], [-1.9, 0.6]]"),
        ("rect = [-3.5, -1.75, -1.2, -1.35]", "rect = [-3.5, -1.75, -2.3, -1.35]"),
        ("rect = [-1.6, -0.7, -0.95, 0.1]", "rect = [-2.3, -1.3, -1.95, -0.7]"),
        ("[rooms.storage]\nrect = [-4.2, -1.8, -0.9, 0.6]", "[rooms.storage]\nrect = [-4.2, -1.8, -1.9, 0.6]"),
    ]),
    "cabinet": ("a cabinet beside the west shelf, 0.45 m west of the start", [
        ('name = "apartment"', 'name = "apartment-storage-cabinet"'),
        ('[[furniture]]\nname = "boxes"',
         '[[furniture]]\nname = "cabinet"\nrect = [-3.75, -1.2, -3.35, -0.3]\n\n[[furniture]]\nname = "boxes"'),
    ]),
    "door": ("the storage door 1 m further east (x -2.0..-1.0), the boxes moved west and the ToKitchen route through the new door", [
        ('name = "apartment"', 'name = "apartment-storage-door"'),
        ("points = [[-4.2, 0.6], [-3.0, 0.6]]", "points = [[-4.2, 0.6], [-2.0, 0.6]]"),
        ("points = [[-2.0, 0.6], [2.0, 0.6]]", "points = [[-1.0, 0.6], [2.0, 0.6]]"),
        ("rect = [-1.6, -0.7, -0.95, 0.1]", "rect = [-3.6, 0.0, -3.0, 0.5]"),
        ("route = [[-2.5, -0.1], [-2.5, 0.9], [-1.8, 1.5], [3.5, 1.5], [4.6, 1.45]]",
         "route = [[-1.5, -0.1], [-1.5, 0.9], [-1.0, 1.5], [3.5, 1.5], [4.6, 1.45]]"),
    ]),
}


def variant_text(name: str, base: str) -> str:
    """apartment.toml's text with variant ``name``'s changes and a header saying what they are."""
    desc, subs = VARIANTS[name]
    text = base
    for old, new in subs:
        if text.count(old) != 1:
            raise ValueError(f"variant {name}: {old!r} occurs {text.count(old)} times in apartment.toml")
        text = text.replace(old, new)
    return (f"# psl_repro floor plan: the default apartment with a storage-room variant (issue 37, docs/coherence.md):\n"
            f"# {desc}. Written by tools/storage_variants.py from apartment.toml; do not edit by hand.\n") + text


def main() -> int:
    base = (DATA / "apartment.toml").read_text(encoding="utf-8")
    for name in VARIANTS:
        (DATA / f"apartment-storage-{name}.toml").write_text(variant_text(name, base), encoding="utf-8")
        print(DATA / f"apartment-storage-{name}.toml")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
