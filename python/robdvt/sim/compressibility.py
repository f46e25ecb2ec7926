"""Compressibility of a vein from its compression ratio: the categories the exam's verdict
reports (exam/verdict.py) and the phantoms' ground truth expects (sim/truth.py), one definition.

compression ratio = 1 − (smallest section area under compression) / (section area at rest),
the section including any clot:

    compressible                ratio ≥ 1 − CLOSED_AREA_FRACTION (the lumen closed)
    partially compressible      PARTIAL_RATIO_MIN ≤ ratio < that: it shrank part-way (a
                                non-occlusive thrombus; the ratio is reported)
    non-compressible            ratio < PARTIAL_RATIO_MIN: it kept its section (a thrombus)
"""

from __future__ import annotations

COMPRESSIBLE = "compressible"
PARTIALLY_COMPRESSIBLE = "partially compressible"
NON_COMPRESSIBLE = "non-compressible"
INCONCLUSIVE = "inconclusive"
VERDICTS = (COMPRESSIBLE, PARTIALLY_COMPRESSIBLE, NON_COMPRESSIBLE, INCONCLUSIVE)
# How bad a verdict is for the patient (a site's verdict is its worst vein's).
SEVERITY = {COMPRESSIBLE: 0, INCONCLUSIVE: 1, PARTIALLY_COMPRESSIBLE: 2, NON_COMPRESSIBLE: 3}

CLOSED_AREA_FRACTION = 0.10   # a lumen this small (of its rest area) counts as closed
PARTIAL_RATIO_MIN = 0.35      # below it the section did not shrink beyond tissue deformation


def category_of_ratio(ratio: float) -> str:
    """The compressibility category of a compression ratio in [0, 1]."""
    if ratio >= 1.0 - CLOSED_AREA_FRACTION:
        return COMPRESSIBLE
    if ratio >= PARTIAL_RATIO_MIN:
        return PARTIALLY_COMPRESSIBLE
    return NON_COMPRESSIBLE


def worst(verdicts) -> str:
    """The most severe of some verdicts (inconclusive when there are none)."""
    verdicts = list(verdicts)
    return max(verdicts, key=SEVERITY.__getitem__) if verdicts else INCONCLUSIVE
