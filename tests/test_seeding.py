import numpy as np
import pytest

from rastergen.seeding import Seeds


def test_same_path_same_numbers():
    a = Seeds(7).child("building", 0, "family").rng().random(5)
    b = Seeds(7).child("building", "0").child("family").rng().random(5)
    assert np.array_equal(a, b)


def test_streams_are_independent_of_each_other_and_of_the_root():
    s = Seeds(7)
    x = s.child("damage").rng().random(4)
    assert not np.array_equal(x, s.child("materials").rng().random(4))
    assert not np.array_equal(x, Seeds(8).child("damage").rng().random(4))
    # drawing more from one stream does not move another
    s.child("materials").rng().random(1000)
    assert np.array_equal(x, s.child("damage").rng().random(4))


def test_label_and_bad_root():
    assert Seeds(3).child("building", 1).label == "3:building/1"
    with pytest.raises(ValueError):
        Seeds(-1)
