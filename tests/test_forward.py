from dataclasses import dataclass

import pytest

from armtune._forward import Forwarded
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.control.pd import ComputedTorquePD


@dataclass(frozen=True)
class _Options:
    substeps: int


@dataclass(frozen=True)
class _Owner:
    options: _Options
    substeps = Forwarded[int]("options")


def test_reads_the_attribute_of_the_same_name_and_is_no_field():
    owner = _Owner(_Options(substeps=3))
    assert owner.substeps == 3
    assert isinstance(_Owner.substeps, Forwarded)
    with pytest.raises(AttributeError):
        owner.substeps = 4  # type: ignore[misc]


def test_fuzzy_pd_reads_law_mode_and_gains_from_its_base():
    base = ComputedTorquePD(kp=[100.0, 50.0], kd=[20.0, 10.0], model_state="measured")
    fz = FuzzyPD(base, rules="critical")
    assert (fz.law, fz.mode, fz.kp, fz.kd) == (base.law, base.mode, base.kp, base.kd)
