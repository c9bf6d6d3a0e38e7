"""The dynamic attention mask schedule and the model's masking/padding behaviour."""

from __future__ import annotations

import torch

from services.blender.domain.model import MaskMode, dynamic_mask, masked_count
from tests.blender.conftest import tiny_model


def test_masked_count_decreases_linearly():
    assert [masked_count(30, i, 3) for i in range(3)] == [30, 20, 10]
    assert [masked_count(7, i, 3) for i in range(3)] == [7, 5, 3]
    assert [masked_count(12, i, 4) for i in range(4)] == [12, 9, 6, 3]
    assert masked_count(5, 0, 1) == 5


def test_dynamic_mask_hides_all_first_then_the_centre():
    n, ctx, total = torch.tensor([9]), 10, 21
    first = dynamic_mask(n, total, ctx, 0, 3)[0]
    assert first.nonzero().flatten().tolist() == list(range(10, 19))  # every missing frame
    second = dynamic_mask(n, total, ctx, 1, 3)[0].nonzero().flatten().tolist()
    third = dynamic_mask(n, total, ctx, 2, 3)[0].nonzero().flatten().tolist()
    assert second == [11, 12, 13, 14, 15, 16]
    assert third == [13, 14, 15]
    assert set(third) <= set(second) <= set(range(10, 19))
    # frames next to the keyframes are revealed first, the centre stays hidden longest
    assert 10 not in second and 18 not in second and 14 in third
    # never hides context or target frames
    assert not first[:10].any() and not first[19:].any()


def test_dynamic_mask_per_window_lengths():
    m = dynamic_mask(torch.tensor([4, 10]), 22, 10, 0, 2)
    assert m[0].sum() == 4 and m[1].sum() == 10


def test_untrained_model_returns_its_interpolated_input():
    model = tiny_model(perturb=False)
    x = torch.randn(2, 24, 134)
    x[..., -1] = 0
    outs = model(x, torch.tensor([12, 12]))
    assert len(outs) == 3  # r = 3 iterations
    nrot = 21 * 6 + 3
    torch.testing.assert_close(outs[-1][..., :nrot], x[..., :nrot])
    assert torch.all(outs[-1][:, 10:22, -1] == 1) and torch.all(outs[-1][:, :10, -1] == 0)


def test_known_frames_are_kept_and_padding_does_not_leak():
    for mode in MaskMode:
        model = tiny_model(mode.value)
        x = torch.randn(1, 20, 134)
        alone = model(x, torch.tensor([8]))[-1]
        padded_x = torch.cat([x, torch.randn(1, 9, 134)], dim=1)
        padded = model(padded_x, torch.tensor([8]), torch.tensor([20]))[-1][:, :20]
        torch.testing.assert_close(alone, padded, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(alone[:, :10, :-1], x[:, :10, :-1])  # context untouched
        torch.testing.assert_close(alone[:, 18:20, :-1], x[:, 18:20, :-1])  # target untouched


def test_ablation_modes_run_one_pass():
    for mode, steps in ((MaskMode.pmt, 3), (MaskMode.no_pg, 1), (MaskMode.no_pg_no_dam, 1)):
        assert len(tiny_model(mode.value)(torch.randn(1, 20, 134), torch.tensor([8]))) == steps
