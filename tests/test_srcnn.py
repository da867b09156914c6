"""The two SR networks: output shape = k x input, parameter counts from the layer spec, Y and RGB modes."""

import pytest
import torch

from training.models.srcnn import ImprovedSRCNN, OriginalSRCNN


def improved_param_count(c: int, d: int, s: int, m: int) -> int:
    """Weights + biases of each layer, plus one PReLU slope per channel after every conv but the deconv."""
    feature = c * d * 5 * 5 + d + d  # 5x5 conv c->d, bias, PReLU(d)
    shrink = d * s * 1 * 1 + s + s  # 1x1 conv d->s, bias, PReLU(s)
    mapping = m * (s * s * 3 * 3 + s + s)  # m x (3x3 conv s->s, bias, PReLU(s))
    expand = s * d * 1 * 1 + d + d  # 1x1 conv s->d, bias, PReLU(d)
    deconv = d * c * 9 * 9 + c  # 9x9 transposed conv d->c, bias
    return feature + shrink + mapping + expand + deconv


def original_param_count(c: int, n1: int = 64, n2: int = 32) -> int:
    return (c * n1 * 9 * 9 + n1) + (n1 * n2 * 1 * 1 + n2) + (n2 * c * 5 * 5 + c)


def n_params(net: torch.nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


@pytest.mark.parametrize("channels", [1, 3])
@pytest.mark.parametrize("scale", [2, 3, 4])
@pytest.mark.parametrize("hw", [(17, 23), (48, 48)])
def test_improved_output_is_k_times_input(channels, scale, hw):
    net = ImprovedSRCNN(channels=channels, scale=scale)
    out = net(torch.rand(2, channels, *hw))
    assert out.shape == (2, channels, hw[0] * scale, hw[1] * scale)


@pytest.mark.parametrize("channels", [1, 3])
def test_original_output_is_k_times_input(channels):
    out = OriginalSRCNN(channels=channels, scale=2)(torch.rand(1, channels, 15, 21))
    assert out.shape == (1, channels, 30, 42)


def test_paper_default_parameter_count():
    # c=1, d=56, s=12, m=4: 1512 + 696 + 4*1320 + 784 + 4537 = 12809
    assert improved_param_count(1, 56, 12, 4) == 12809
    assert n_params(ImprovedSRCNN()) == 12809


@pytest.mark.parametrize("c,d,s,m", [(1, 56, 12, 4), (3, 56, 12, 4), (1, 32, 5, 1), (3, 48, 16, 2)])
def test_improved_parameter_count_matches_layer_spec(c, d, s, m):
    assert n_params(ImprovedSRCNN(channels=c, d=d, s=s, m=m)) == improved_param_count(c, d, s, m)


@pytest.mark.parametrize("c", [1, 3])
def test_original_parameter_count_matches_layer_spec(c):
    # c=1: 5248 + 2080 + 801 = 8129 (the 9-1-5 network of Dong et al.)
    assert n_params(OriginalSRCNN(channels=c)) == original_param_count(c)
    assert original_param_count(1) == 8129


def test_improved_has_m_mapping_layers_and_no_bicubic():
    net = ImprovedSRCNN(m=6)
    assert len(net.mapping) == 6
    # the improved network never sees an upscaled input: its first conv runs at LR resolution
    seen = {}
    net.feature.register_forward_hook(lambda mod, inp, out: seen.update(hw=out.shape[-2:]))
    net(torch.rand(1, 1, 10, 12))
    assert tuple(seen["hw"]) == (10, 12)
