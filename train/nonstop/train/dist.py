"""Data-parallel training over processes: torchrun --nproc_per_node N -m nonstop.train.train --config ... --out ...

torchrun sets RANK, WORLD_SIZE and LOCAL_RANK; each rank draws its own windows, PyTorch DDP averages the gradients,
so every rank holds the same weights after each step. Without torchrun there is one process and every function here
is the identity (or a no-op). gloo on CPU, NCCL on GPU.
"""

import os
from collections.abc import Callable

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel


def setup() -> tuple[int, int, torch.device]:
    """-> (rank, world size, device): joins the process group when torchrun started this process."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    cuda = torch.cuda.is_available()
    if world == 1:
        return 0, 1, torch.device("cuda" if cuda else "cpu")
    local = int(os.environ.get("LOCAL_RANK", "0"))
    dev = torch.device("cuda", local) if cuda else torch.device("cpu")
    if cuda:
        torch.cuda.set_device(dev)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if cuda else "gloo")
    return dist.get_rank(), dist.get_world_size(), dev


def world() -> int:
    return dist.get_world_size() if dist.is_initialized() else 1


def barrier() -> None:
    """waits until every rank is here."""
    if world() > 1:
        dist.barrier()


def close() -> None:
    """leaves the process group together: every rank waits for the others first (a rank that tore its group down while
    another was still writing its last checkpoint was seen to abort under load)."""
    if dist.is_initialized():
        if world() > 1:
            dist.barrier()
        dist.destroy_process_group()


class Step(torch.nn.Module):
    """the parameters one stage trains, as the module DDP wraps; forward(batch, step) is the stage's step."""

    def __init__(self, params: list[torch.nn.Parameter], fn: Callable) -> None:
        super().__init__()
        for j, p in enumerate(params):
            self.register_parameter(f"p{j}", p)
        self.fn = fn

    def forward(self, batch: dict, i: int) -> dict:
        return self.fn(batch, i)


def wrap(params: list[torch.nn.Parameter], fn: Callable, dev: torch.device) -> Callable:
    """a stage's parameters and step fn(batch, i) -> {name: loss} -> the step to call: fn itself for one process,
    else fn under DDP (its construction copies rank 0's weights to every rank; backward averages the gradients)."""
    if world() == 1:
        return fn
    ids = [dev.index] if dev.type == "cuda" else None
    return DistributedDataParallel(Step(params, fn), device_ids=ids, find_unused_parameters=False)


def mean(vals: dict[str, float], dev: torch.device) -> dict[str, float]:
    """{name: this rank's value} -> {name: the mean over ranks} (collective: every rank calls it at the same step)."""
    if world() == 1:
        return vals
    t = torch.tensor(list(vals.values()), dtype=torch.float64, device=dev)
    dist.all_reduce(t)
    return {k: float(v) / world() for k, v in zip(vals, t.tolist())}


def spread(params: list[torch.Tensor]) -> float:
    """-> the largest difference between ranks in any weight (0.0 when every rank holds the same weights)."""
    if world() == 1:
        return 0.0
    flat = torch.cat([p.detach().reshape(-1).double() for p in params])
    hi, lo = flat.clone(), flat.clone()
    dist.all_reduce(hi, dist.ReduceOp.MAX)
    dist.all_reduce(lo, dist.ReduceOp.MIN)
    return float((hi - lo).max())


def total(t: torch.Tensor) -> torch.Tensor:
    """t -> t summed over ranks, in place."""
    if world() > 1:
        dist.all_reduce(t)
    return t


def from_rank0(*ts: torch.Tensor) -> None:
    """tensors -> rank 0's values on every rank, in place."""
    if world() > 1:
        for t in ts:
            dist.broadcast(t.data, 0)
