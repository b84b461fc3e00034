"""Shared check of the SACD and MaskableA2C tests: one real update leaves masked logits exactly untouched."""

from collections.abc import Callable

import torch as th
from torch import nn


def assert_masked_logits_frozen(hooked: nn.Module, head: nn.Linear, valid: th.Tensor, update: Callable[[], None],
                                never_valid: int = 5) -> None:
    """Run ``update`` (one optimizer step of the algorithm's own loss) with a hook on ``hooked`` (whose output
    are the raw logits) and check: masked logits get exactly zero gradient, valid ones some, and the output
    weights of the action ``never_valid`` (masked in every row) get no gradient and do not move."""
    logits_grads: list[th.Tensor] = []

    def keep_grad(module, inputs, output):
        if output.requires_grad:
            output.register_hook(lambda grad: logits_grads.append(grad.clone()))

    handle = hooked.register_forward_hook(keep_grad)
    before = head.weight.detach().clone(), head.bias.detach().clone()
    try:
        update()
    finally:
        handle.remove()
    assert len(logits_grads) == 1
    grad = logits_grads[0]
    assert th.all(grad[~valid] == 0.0)  # exactly zero, not merely small
    assert th.any(grad[valid] != 0.0)
    assert th.all(head.weight.grad[never_valid] == 0.0) and head.bias.grad[never_valid] == 0.0
    assert th.equal(head.weight[never_valid], before[0][never_valid]) and head.bias[never_valid] == before[1][never_valid]
    assert not th.equal(head.weight, before[0])
