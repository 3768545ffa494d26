#!/usr/bin/python3
"""Work done against time taken: FLOPs of a training step of each APE network, the GFLOP/s
it reaches, and the machine's GEMM peak (float32, and bfloat16 where the CPU has it).

    /usr/bin/python3 bench/ape_flops.py --threads 1 2 --batch 32

FLOPs are counted from the layers' shapes (forward hooks on Conv2d and Linear: 2 x the
multiply-adds), for a training step as forward + backward: the backward pass computes the
weight gradients (as many FLOPs as the forward) and the input gradients (as many again, except
for the first layer, whose input needs none). Batch norm, ReLU, the loss and Adam are left out:
they are a few percent of the arithmetic (and memory-bound). The step is timed as
bench/ape_torch_compare.py times it (zero_grad, forward, MSE loss, backward, Adam; median of
--iters after --warmup), in python3-torch 1.13, the libtorch graspose links. The networks are
the cpu preset's (bench/ape_torch_compare.py's modules) and the ResNets at other widths.

Prints one JSON object per line.
"""

import argparse
import json
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, __file__.rsplit("/", 1)[0])
import ape_torch_compare as ape  # noqa: E402


def forward_flops(module, images, forward):
    """Forward FLOPs of one pass over `images`, and those of the first layer."""
    counts = []

    def hook(layer, inputs, output):
        if isinstance(layer, nn.Conv2d):
            per_output = 2 * (layer.in_channels // layer.groups) * layer.kernel_size[0] * \
                layer.kernel_size[1]
            counts.append(per_output * output.numel())
        elif isinstance(layer, nn.Linear):
            counts.append(2 * layer.in_features * output.numel())

    handles = [m.register_forward_hook(hook) for m in module.modules()
               if isinstance(m, (nn.Conv2d, nn.Linear))]
    with torch.no_grad():
        module.eval()
        forward(images)
        module.train()
    for handle in handles:
        handle.remove()
    return sum(counts), (counts[0] if counts else 0)


def time_step(module, images, forward, warmup, iters, autocast_bf16=False):
    with torch.no_grad():
        module.eval()
        targets = [torch.randn(o.shape) for o in forward(images)]
        module.train()
    optimizer = torch.optim.Adam(module.parameters(), lr=1e-3)
    times = []
    for i in range(warmup + iters):
        start = time.perf_counter()
        optimizer.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast_bf16):
            outputs = forward(images)
            loss = sum(F.mse_loss(o.float(), t) for o, t in zip(outputs, targets))
        loss.backward()
        optimizer.step()
        if i >= warmup:
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def gemm_gflops(n, dtype, iters=10):
    a = torch.randn(n, n).to(dtype)
    b = torch.randn(n, n).to(dtype)
    torch.mm(a, b)
    times = []
    for _ in range(iters):
        start = time.perf_counter()
        torch.mm(a, b)
        times.append(time.perf_counter() - start)
    return 2.0 * n ** 3 / min(times) / 1e9


def cases():
    for name, module, shape, forward in ape.make_cases():
        yield name, module, shape, forward
    for width in (32, 64):
        net = ape.ResNet(input_channels=3, base_width=width, num_outputs=9)
        yield f"rotation_width{width}", net, (3, 64, 64), (lambda n: (lambda x: [n(x)]))(net)
    net = ape.ResNet(input_channels=3, base_width=16, num_outputs=9)
    yield "rotation_crop96", net, (3, 96, 96), (lambda n: (lambda x: [n(x)]))(net)
    net = ape.ResNet(input_channels=3, base_width=16, num_outputs=9)
    yield "rotation_crop128", net, (3, 128, 128), (lambda n: (lambda x: [n(x)]))(net)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--iters", type=int, default=8)
    parser.add_argument("--gemm-size", type=int, default=2048)
    parser.add_argument("--bf16", action="store_true", help="also time each step under bf16 autocast")
    args = parser.parse_args()
    torch.manual_seed(0)
    for threads in args.threads:
        torch.set_num_threads(threads)
        peak = {"kind": "gemm", "threads": threads, "n": args.gemm_size,
                "float32_gflops": gemm_gflops(args.gemm_size, torch.float32)}
        try:
            peak["bfloat16_gflops"] = gemm_gflops(args.gemm_size, torch.bfloat16)
        except RuntimeError as error:  # no bf16 GEMM on this build
            peak["bfloat16_error"] = str(error).splitlines()[0]
        print(json.dumps(peak), flush=True)
        for name, module, shape, forward in cases():
            images = torch.randn(args.batch, *shape)
            fwd, first = forward_flops(module, images, forward)
            step_flops = 3 * fwd - first
            seconds = time_step(module, images, forward, args.warmup, args.iters)
            row = {"kind": "network", "name": name, "threads": threads, "batch": args.batch,
                   "params": sum(p.numel() for p in module.parameters()),
                   "gflop_per_step": step_flops / 1e9, "ms_per_step": 1e3 * seconds,
                   "gflops": step_flops / seconds / 1e9}
            if args.bf16:
                bf16 = time_step(module, images, forward, args.warmup, args.iters, True)
                row["ms_per_step_bf16_autocast"] = 1e3 * bf16
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
