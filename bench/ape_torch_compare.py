#!/usr/bin/python3
"""The APE pose networks (cpu preset sizes) in plain torch.nn, timed as bench/ape_compare_bench.

Side-by-side of graspose's libtorch networks with PyTorch's Python front end on the same
library (Debian's python3-torch 1.13 wraps the libtorch1.13 that graspose links). Run it with
Debian's interpreter, which has torch (a pyenv python3 first on PATH does not):

    /usr/bin/python3 bench/ape_torch_compare.py --threads 2
    bench/ape_compare.sh   # both sides, interleaved, as a Markdown table

The modules below replicate src/learn/resnet.cpp and src/learn/hourglass.cpp layer by layer,
with the same module and parameter names, so --dump-params prints exactly what
`ape_compare_bench --dump-params` prints (ape_compare.sh diffs the two before timing).

Prints one JSON object per network, as the C++ side: {"impl", "name", "params", "threads",
"train_step_ms", "infer_ms", ...}, times being medians over the timed iterations (wall clock,
ms). Training step: zero_grad, forward, MSE loss against a fixed random target (summed over the
stacks of a stacked hourglass), backward, Adam step (lr 1e-3), batch 32. Inference: eval(),
torch.no_grad(), batch 1. Optimizer and loss use PyTorch's defaults, as a user would.
"""

import argparse
import json
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

# ---- ResNet (src/learn/resnet.cpp: torchvision's layout) -------------------------------------


def _conv(in_channels, out_channels, kernel, stride):
    return nn.Conv2d(in_channels, out_channels, kernel, stride=stride, padding=kernel // 2,
                     bias=False)


def _downsample(in_channels, out_channels, stride):
    if stride == 1 and in_channels == out_channels:
        return None
    return nn.Sequential(_conv(in_channels, out_channels, 1, stride), nn.BatchNorm2d(out_channels))


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, in_channels, planes, stride):
        super().__init__()
        self.conv1 = _conv(in_channels, planes, 3, stride)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = _conv(planes, planes, 3, 1)
        self.bn2 = nn.BatchNorm2d(planes)
        self.downsample = _downsample(in_channels, planes * self.expansion, stride)

    def forward(self, x):
        out = torch.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        out += self.downsample(x) if self.downsample is not None else x
        return torch.relu(out)


class ResNet(nn.Module):
    """Depth 18 only (the preset's), i.e. basic blocks [2, 2, 2, 2]."""

    def __init__(self, input_channels, base_width, num_outputs, blocks=(2, 2, 2, 2)):
        super().__init__()
        width = base_width
        self.conv1 = nn.Conv2d(input_channels, width, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.in_channels = width
        self.layer1 = self._stage(width, blocks[0], 1)
        self.layer2 = self._stage(2 * width, blocks[1], 2)
        self.layer3 = self._stage(4 * width, blocks[2], 2)
        self.layer4 = self._stage(8 * width, blocks[3], 2)
        self.fc = nn.Linear(self.in_channels, num_outputs) if num_outputs > 0 else None
        # torchvision's initialisation, as ResNetImpl: Kaiming-normal fan-out convolutions.
        for module in self.modules():
            if isinstance(module, nn.Conv2d):
                nn.init.kaiming_normal_(module.weight, mode="fan_out", nonlinearity="relu")

    def _stage(self, planes, blocks, stride):
        layers = []
        for i in range(blocks):
            layers.append(BasicBlock(self.in_channels, planes, stride if i == 0 else 1))
            self.in_channels = planes * BasicBlock.expansion
        return nn.Sequential(*layers)

    def forward(self, images):
        x = torch.relu(self.bn1(self.conv1(images)))
        x = F.max_pool2d(x, kernel_size=3, stride=2, padding=1)
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        x = F.adaptive_avg_pool2d(x, (1, 1)).flatten(1)
        return self.fc(x) if self.fc is not None else x


# ---- Stacked hourglass (src/learn/hourglass.cpp: Newell et al. 2016) --------------------------


def _hg_conv(in_channels, out_channels, kernel, bias=True):
    return nn.Conv2d(in_channels, out_channels, kernel, padding=kernel // 2, bias=bias)


class ResidualModule(nn.Module):
    """Pre-activation bottleneck: BN-ReLU-1x1 (out/2)-BN-ReLU-3x3 (out/2)-BN-ReLU-1x1 (out)."""

    def __init__(self, in_channels, out_channels):
        super().__init__()
        middle = out_channels // 2
        self.bn1 = nn.BatchNorm2d(in_channels)
        self.conv1 = _hg_conv(in_channels, middle, 1)
        self.bn2 = nn.BatchNorm2d(middle)
        self.conv2 = _hg_conv(middle, middle, 3)
        self.bn3 = nn.BatchNorm2d(middle)
        self.conv3 = _hg_conv(middle, out_channels, 1)
        self.skip = _hg_conv(in_channels, out_channels, 1) if in_channels != out_channels else None

    def forward(self, x):
        out = self.conv1(torch.relu(self.bn1(x)))
        out = self.conv2(torch.relu(self.bn2(out)))
        out = self.conv3(torch.relu(self.bn3(out)))
        return out + (self.skip(x) if self.skip is not None else x)


def _residuals(channels, count):
    return nn.Sequential(*[ResidualModule(channels, channels) for _ in range(count)])


class Hourglass(nn.Module):
    def __init__(self, depth, channels, residuals):
        super().__init__()
        self.up = _residuals(channels, residuals)
        self.down = _residuals(channels, residuals)
        if depth > 1:
            self.inner = Hourglass(depth - 1, channels, residuals)
            self.bottom = None
        else:
            self.inner = None
            self.bottom = _residuals(channels, residuals)
        self.after_inner = _residuals(channels, residuals)

    def forward(self, x):
        up = self.up(x)
        low = self.down(F.max_pool2d(x, 2, 2))
        low = self.inner(low) if self.inner is not None else self.bottom(low)
        low = self.after_inner(low)
        return up + F.interpolate(low, size=(x.size(2), x.size(3)), mode="nearest")


class StackedHourglass(nn.Module):
    def __init__(self, input_channels, stacks, depth, channels, residuals, num_heatmaps):
        super().__init__()
        stem_first = max(2, (channels // 4) & ~1)
        stem_middle = max(2, (channels // 2) & ~1)
        self.stacks = stacks
        self.stem_conv = nn.Conv2d(input_channels, stem_first, 7, stride=2, padding=3, bias=False)
        self.stem_bn = nn.BatchNorm2d(stem_first)
        self.stem_before_pool = nn.Sequential(ResidualModule(stem_first, stem_middle))
        self.stem_after_pool = nn.Sequential(ResidualModule(stem_middle, stem_middle),
                                             ResidualModule(stem_middle, channels))
        self.hourglasses = nn.ModuleList()
        self.features = nn.ModuleList()
        self.feature_bns = nn.ModuleList()
        self.heads = nn.ModuleList()
        self.feature_merges = nn.ModuleList()
        self.heatmap_merges = nn.ModuleList()
        for stack in range(stacks):
            self.hourglasses.append(Hourglass(depth, channels, residuals))
            self.features.append(nn.Sequential(*_residuals(channels, residuals),
                                               _hg_conv(channels, channels, 1, bias=False)))
            self.feature_bns.append(nn.BatchNorm2d(channels))
            self.heads.append(_hg_conv(channels, num_heatmaps, 1))
            if stack + 1 < stacks:
                self.feature_merges.append(_hg_conv(channels, channels, 1))
                self.heatmap_merges.append(_hg_conv(num_heatmaps, channels, 1))

    def forward(self, images):
        x = torch.relu(self.stem_bn(self.stem_conv(images)))
        x = self.stem_before_pool(x)
        x = self.stem_after_pool(F.max_pool2d(x, 2, 2))
        heatmaps = []
        for stack in range(self.stacks):
            hourglass = self.hourglasses[stack](x)
            features = torch.relu(self.feature_bns[stack](self.features[stack](hourglass)))
            heatmap = self.heads[stack](features)
            if stack + 1 < self.stacks:
                x = x + self.feature_merges[stack](features) + self.heatmap_merges[stack](heatmap)
            heatmaps.append(heatmap)
        return heatmaps


# ---- The cases (cpu preset sizes, as ape_compare_bench.cpp) -----------------------------------


def make_cases():
    """(name, module, per-sample input shape, forward returning the list of outputs).

    The sizes are written out here; they are rigid::ApeNetworkPreset("cpu")'s
    (src/rigid/ape_config.cpp), which ape_compare_bench reads, and ape_compare.sh stops when the
    two sides' parameters differ.
    """
    detector = StackedHourglass(input_channels=3, stacks=1, depth=3, channels=16, residuals=1,
                                num_heatmaps=3)
    position = StackedHourglass(input_channels=3, stacks=2, depth=3, channels=32, residuals=1,
                                num_heatmaps=1)
    depth = ResNet(input_channels=4, base_width=16, num_outputs=5)
    rotation = ResNet(input_channels=3, base_width=16, num_outputs=9)
    return [
        ("detector", detector, (3, 96, 128), detector),
        ("position", position, (3, 64, 64), position),
        ("depth", depth, (4, 64, 64), lambda x: [depth(x)]),
        ("rotation", rotation, (3, 64, 64), lambda x: [rotation(x)]),
    ]


def measure(name, module, sample_shape, forward, args):
    module.train()
    images = torch.randn(args.batch, *sample_shape)
    with torch.no_grad():
        # Targets of the outputs' shapes; computed without touching the batch-norm statistics.
        module.eval()
        targets = [torch.randn(output.shape) for output in forward(images)]
        module.train()
    optimizer = torch.optim.Adam(module.parameters(), lr=1e-3)
    train_ms = []
    for i in range(args.warmup + args.train_iters):
        start = time.perf_counter()
        optimizer.zero_grad()
        outputs = forward(images)
        loss = F.mse_loss(outputs[0], targets[0])
        for output, target in zip(outputs[1:], targets[1:]):
            loss = loss + F.mse_loss(output, target)
        loss.backward()
        optimizer.step()
        if i >= args.warmup:
            train_ms.append(1e3 * (time.perf_counter() - start))

    module.eval()
    image = torch.randn(1, *sample_shape)
    infer_ms = []
    with torch.no_grad():
        for i in range(args.warmup + args.infer_iters):
            start = time.perf_counter()
            forward(image)
            if i >= args.warmup:
                infer_ms.append(1e3 * (time.perf_counter() - start))
    module.train()
    return {
        "impl": "python",
        "name": name,
        "params": sum(p.numel() for p in module.parameters()),
        "threads": torch.get_num_threads(),
        "batch": args.batch,
        "train_step_ms": statistics.median(train_ms),
        "train_step_ms_min": min(train_ms),
        "infer_ms": statistics.median(infer_ms),
        "infer_ms_min": min(infer_ms),
        "torch": torch.__version__,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2, help="intra-op threads (>= 1)")
    parser.add_argument("--warmup", type=int, default=3, help="untimed iterations first")
    parser.add_argument("--train-iters", type=int, default=10, help="timed training steps")
    parser.add_argument("--infer-iters", type=int, default=30, help="timed inference passes")
    parser.add_argument("--batch", type=int, default=32, help="training batch size")
    parser.add_argument("--network", choices=["detector", "position", "depth", "rotation"],
                        help="only this network (default: all)")
    parser.add_argument("--dump-params", action="store_true",
                        help="print 'network name [shape]' per parameter instead of timing")
    args = parser.parse_args()
    if args.threads < 1 or args.warmup < 0 or args.train_iters < 1 or args.infer_iters < 1 \
            or args.batch < 1:
        parser.error("threads, train-iters, infer-iters and batch must be >= 1, warmup >= 0")
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    for name, module, sample_shape, forward in make_cases():
        if args.network is not None and name != args.network:
            continue
        if args.dump_params:
            for key, parameter in module.named_parameters():
                print(f"{name} {key} [{', '.join(str(s) for s in parameter.shape)}]")
        else:
            print(json.dumps(measure(name, module, sample_shape, forward, args)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
