"""The CHP's first layer: the fast backward gives bitwise the gradient of PyTorch's embedding_bag."""

import pytest
import torch

from core.agents.networks import BatchedQNetwork


def _reference(net, idx):
    """The same product through PyTorch's own embedding_bag (and its sorted dense backward)."""
    k, b, _ = idx.shape
    in_dim = net.w1.shape[1]
    flat = (idx + (torch.arange(k) * in_dim)[:, None, None]).reshape(k * b, -1)
    first = torch.nn.functional.embedding_bag(flat, net.w1.reshape(k * in_dim, -1), mode="sum")
    h = torch.relu(first.reshape(k, b, -1) + net.b1)
    h = torch.relu(torch.baddbmm(net.b2, h, net.w2))
    out = torch.baddbmm(net.b3, h, net.w3)
    return out[..., :1] + out[..., 1:] - out[..., 1:].mean(dim=-1, keepdim=True)


@pytest.mark.parametrize(
    "k, b, n", [(5, 64, 7), (12, 64, 7), (16, 256, 10), (20, 256, 10), (50, 256, 16), (100, 256, 10)]
)
def test_index_input_gradient_is_bitwise_embedding_bags(k, b, n):
    torch.manual_seed(k)
    net = BatchedQNetwork(k, n + k * n, n, hidden=64, dueling=True)
    s = torch.randint(0, n, (b, k))
    idx = torch.cat([s.T[:, :, None], (n + torch.arange(k)[None, :] * n + s)[None].expand(k, b, k)], dim=2)
    out = net(idx)
    ref = _reference(net, idx)
    assert torch.equal(ref, out)
    g = torch.randn_like(ref)
    (ref * g).sum().backward()
    slow = net.w1.grad.clone()
    net.w1.grad = None
    (net(idx) * g).sum().backward()
    assert torch.equal(net.w1.grad.view(torch.int32), slow.view(torch.int32))  # signed zeros too
    assert slow.abs().sum() > 0


def test_unshared_columns_keep_the_per_column_backward():
    """Global columns that differ between groups (not the CHP's input) take the per-column scatter: the
    same gradient as PyTorch's."""
    k, b, n = 20, 256, 10
    torch.manual_seed(3)
    net = BatchedQNetwork(k, n + k * n, n, hidden=64, dueling=True)
    s = torch.randint(0, n, (k, b, k))  # every group its own global state
    idx = torch.cat([s[:, :, :1], n + torch.arange(k)[None, None, :] * n + s], dim=2)
    assert idx.numel() > 32_768 and not torch.equal(idx[1:, :, 1:], idx[:-1, :, 1:])
    g = torch.randn(k, b, n)
    (_reference(net, idx) * g).sum().backward()
    slow = net.w1.grad.clone()
    net.w1.grad = None
    (net(idx) * g).sum().backward()
    assert torch.equal(net.w1.grad.view(torch.int32), slow.view(torch.int32))
