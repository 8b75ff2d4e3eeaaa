import dataclasses

import numpy as np
import pytest

import trajik.references as refs
from trajik.exceptions import InvalidReference
from trajik.references import Line, PathReference, Sinusoidal


def test_public_names_resolve():
    for name in refs.__all__:
        assert getattr(refs, name) is not None
    for name in ("Samples", "PoseSamples", "profile_from_name", "VectorReference", "PoseReference"):
        assert name in refs.__all__


def test_samples_fields():
    assert refs.Samples._fields == ("t", "x", "xd", "xdd", "xddd")
    assert refs.PoseSamples._fields == ("t", "p", "v", "a", "j", "R", "w", "wd")


def test_references_are_frozen():
    ref = PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ref.duration = 2.0


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), -1.0), "duration"),
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 0.0), "duration"),
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), "1"), "duration"),
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 1.0, np.nan), "t_start"),
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), "sinusoidal", 1.0), "profile"),
        (lambda: PathReference([0, 0, 0], Sinusoidal(), 1.0), "path"),
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 1.0).sample([[0.1]]), "t"),
        (lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 1.0).sample("x"), "t"),
        (
            lambda: PathReference(Line([0, 0, 0], [1, 0, 0]), Sinusoidal(), 1.0).sample(
                [0, np.inf]
            ),
            "t[1]",
        ),
        (lambda: refs.ConstantVector([]), "value"),
        (lambda: refs.ConstantVector([1.0, np.nan]), "value"),
        (lambda: refs.ConstantVector([1.0], t_start=1.0, t_end=0.0), "t_end"),
    ],
)
def test_bad_input(call, field):
    with pytest.raises(InvalidReference) as info:
        call()
    assert str(info.value).startswith(field)
    assert isinstance(info.value, ValueError)
