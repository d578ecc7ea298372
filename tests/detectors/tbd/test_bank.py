import numpy as np
import pytest

from detectors.tbd.bank import HmmFilterBank, ViterbiFilterBank, forget
from detectors.tbd.transitions import filter_bank_patches


def test_forgetting_factor_recursion():
    stat = np.zeros(2)
    for increment in ([1.0, -1.0], [1.0, -1.0], [0.0, 0.0]):
        stat = forget(stat, np.array(increment), 0.75)
    # l1 = 0.25 inc; l2 = 0.75 * 0.25 + 0.25 = 0.4375; l3 = 0.75 * 0.4375.
    assert np.allclose(stat, [0.328125, -0.328125])


def test_warping_moves_the_hmm_map_with_the_background():
    bank = HmmFilterBank(filter_bank_patches(2, 2, 0.1), 1e-3, 0.9, (30, 40))
    peaked = np.full((30, 40), 1e-6, np.float32)
    peaked[10, 12] = 1.0
    bank.maps = [peaked / peaked.sum(), peaked / peaked.sum()]
    shift = np.array([[1.0, 0.0, 5.0], [0.0, 1.0, -3.0], [0.0, 0.0, 1.0]])  # 5 right, 3 up
    bank.warp(shift)
    for values in bank.maps:
        assert np.unravel_index(np.argmax(values), values.shape) == (7, 17)
        assert abs(values.sum(dtype=np.float64) - 1.0) < 1e-5


def test_warping_moves_the_viterbi_map_and_fills_the_border_with_the_floor():
    bank = ViterbiFilterBank(filter_bank_patches(1, 1, 0.1), 1e-3, 0.9, (30, 40))
    scores = np.full((30, 40), -10.0, np.float32)
    scores[10, 12] = 0.0
    bank.maps = [scores]
    bank.warp(np.array([[1.0, 0.0, 5.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    (values,) = bank.maps
    assert values.max() == 0.0 and values[10, 17] == 0.0
    assert np.allclose(values[:, :5], bank.log_floor)  # no source left of x = 5


def test_each_filter_of_a_bank_gets_its_shift_and_a_wrong_count_is_refused():
    patch = np.ones((1, 1), np.float32)  # move exactly by the shift
    bank = HmmFilterBank((patch, patch), 1e-6, 0.9, (20, 20), shifts=((3, 0), (0, -2)))
    peaked = np.full((20, 20), 1e-9, np.float32)
    peaked[10, 10] = 1.0
    bank.maps = [peaked.copy(), peaked.copy()]
    bank.step(np.ones((20, 20), np.float32))
    assert np.unravel_index(np.argmax(bank.maps[0]), (20, 20)) == (10, 13)
    assert np.unravel_index(np.argmax(bank.maps[1]), (20, 20)) == (8, 10)
    vbank = ViterbiFilterBank((patch,), 1e-6, 0.9, (20, 20), shifts=((-4, 1),))
    scores = np.full((20, 20), -30.0, np.float32)
    scores[10, 10] = 0.0
    vbank.maps = [scores]
    vbank.step(np.zeros((20, 20), np.float32))
    assert np.unravel_index(np.argmax(vbank.maps[0]), (20, 20)) == (11, 6)
    with pytest.raises(ValueError, match="got 1 shifts for 2 patches"):
        HmmFilterBank((patch, patch), 1e-3, 0.9, (5, 5), shifts=((1, 0),))
