#!/usr/bin/python3
"""Converts VGN's weights (a ConvNet state_dict, e.g. the published vgn_conv.pth) into the file
nbvgrasp's `vgn` grasp detector loads (grasp.vgn_model).

LibTorch 1.13's torch::pickle_load reads a zip-format torch.save file holding a plain dict of
tensors, but turns the collections.OrderedDict that torch.save(net.state_dict()) writes into None,
and cannot read PyTorch's legacy (pre-1.6) format at all. This script loads either with Python's
torch, checks every tensor against VGN's ConvNet (vgn/src/vgn/networks.py), and saves a plain dict
of contiguous float32 CPU tensors in the zip format.

Needs only Debian's python3-torch (not the vgn package):

    /usr/bin/python3 scripts/convert_vgn_weights.py vgn_conv.pth vgn_conv.pt
"""

import argparse
import sys

import torch

# (name, shape) of every tensor of vgn's ConvNet: Encoder(1, [16, 32, 64], [5, 3, 3]) with stride
# 2, Decoder(64, [64, 32, 16], [3, 3, 5]), heads conv_qual, conv_rot, conv_width with 5^3 kernels.
_LAYERS = [
    ("encoder.conv1", 1, 16, 5),
    ("encoder.conv2", 16, 32, 3),
    ("encoder.conv3", 32, 64, 3),
    ("decoder.conv1", 64, 64, 3),
    ("decoder.conv2", 64, 32, 3),
    ("decoder.conv3", 32, 16, 5),
    ("conv_qual", 16, 1, 5),
    ("conv_rot", 16, 4, 5),
    ("conv_width", 16, 1, 5),
]
EXPECTED = []
for _name, _cin, _cout, _k in _LAYERS:
    EXPECTED.append((_name + ".weight", (_cout, _cin, _k, _k, _k)))
    EXPECTED.append((_name + ".bias", (_cout,)))


def load_state_dict(path):
    """Loads a state_dict; accepts a checkpoint dict with a 'state_dict' or 'model' entry and the
    'module.' prefix that torch.nn.DataParallel adds."""
    obj = torch.load(path, map_location="cpu")
    if isinstance(obj, dict) and not any(torch.is_tensor(v) for v in obj.values()):
        for key in ("state_dict", "model", "model_state_dict"):
            if isinstance(obj.get(key), dict):
                obj = obj[key]
                break
    if not isinstance(obj, dict):
        raise ValueError(
            f"{path}: expected a state_dict (a dict of tensors), got {type(obj).__name__}")
    out = {}
    for key, value in obj.items():
        if isinstance(key, str) and key.startswith("module."):
            key = key[len("module."):]
        out[key] = value
    return out


def convert(state_dict, source="state_dict"):
    """Checks the tensors against VGN's ConvNet and returns a plain dict of float32 tensors in
    the order of networks.py. Raises ValueError naming the tensor on a mismatch."""
    out = {}
    for name, shape in EXPECTED:
        if name not in state_dict:
            raise ValueError(f"{source}: tensor '{name}' (shape {list(shape)}) is missing; "
                             "not a state_dict of VGN's ConvNet?")
        t = state_dict[name]
        if not torch.is_tensor(t):
            raise ValueError(f"{source}: '{name}' is not a tensor")
        if tuple(t.shape) != shape:
            raise ValueError(f"{source}: tensor '{name}' has shape {list(t.shape)}, "
                             f"expected {list(shape)}")
        # clone(): a view would otherwise drag its whole storage into the file.
        out[name] = t.detach().to("cpu", torch.float32).contiguous().clone()
    extra = sorted(set(state_dict) - set(out))
    if extra:
        raise ValueError(f"{source}: unexpected tensor(s) {extra}; not VGN's ConvNet?")
    return out


def save(tensors, path):
    # A plain dict, not an OrderedDict: LibTorch's unpickler cannot read the latter.
    torch.save(dict(tensors), path, _use_new_zipfile_serialization=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="VGN state_dict, e.g. vgn_conv.pth")
    parser.add_argument("output", help="file for grasp.vgn_model, e.g. vgn_conv.pt")
    args = parser.parse_args(argv)
    try:
        tensors = convert(load_state_dict(args.input), args.input)
    except (ValueError, OSError, RuntimeError) as e:
        print(f"convert_vgn_weights: {e}", file=sys.stderr)
        return 1
    save(tensors, args.output)
    count = sum(t.numel() for t in tensors.values())
    print(f"convert_vgn_weights: wrote {args.output} ({len(tensors)} tensors, {count} weights)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
