#!/usr/bin/python3
"""Writes the references of tests/grasp_vgn_test.cpp into this folder. Run once, by hand, with
Debian's python3-torch, python3-numpy and python3-scipy (not the pyenv python):

    NBVGRASP_VGN_FIXTURE_OUT=/tmp/vgn-fix build/tests/grasp_vgn_test \
        --gtest_filter=VgnFixture.*            # writes /tmp/vgn-fix/real_grid.npy (our TsdfVolume)
    cp /tmp/vgn-fix/real_grid.npy tests/data/vgn/
    /usr/bin/python3 tests/data/vgn/make_fixture.py

Files:
  weights.pt             a VGN ConvNet with random weights (seed 0), converted by
                         scripts/convert_vgn_weights.py
  forward_{random,real}.npy  PyTorch's outputs (quality, rot x4, width) at every 17th voxel
  process_{index,value}.npy  the voxels (C-order index) the post-processing reference keeps, and
                         their processed quality
  select_reference.npy   its selected grasps: i, j, k, quality, qx, qy, qz, qw, width (voxels)
  ordered_dict.pth, wrong_shape.pt, missing_tensor.pt, extra_tensor.pt: small bad weight files

The network is written here from VGN's description (networks.py: layer names, channels, kernels,
strides, nearest upsampling to 10, 20, 40); the post-processing reference uses scipy.ndimage as
VGN's detection.py describes (Gaussian sigma 1 "nearest", band mask by binary dilation, width limits,
threshold, maximum_filter size 4).
"""

import collections
import os
import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from scipy import ndimage

HERE = os.path.dirname(os.path.abspath(__file__))
sys.dont_write_bytecode = True  # no __pycache__ in scripts/
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "scripts"))
import convert_vgn_weights  # noqa: E402

N = 40
SAMPLE_STRIDE = 17
PROCESS_THRESHOLD = 0.6  # grasp_vgn_test.cpp reference_options()


def lcg_uniform(seed, count):
    """The generator the C++ test shares: 32-bit LCG, 24-bit uniforms, exact in float32."""
    out = np.empty(count, dtype=np.float32)
    s = seed
    for i in range(count):
        s = (s * 1664525 + 1013904223) & 0xFFFFFFFF
        out[i] = (s >> 8) / 16777216.0
    return out


def conv3d(cin, cout, k, stride=1):
    return nn.Conv3d(cin, cout, k, stride=stride, padding=k // 2)


class Net(nn.Module):
    """VGN's ConvNet, module names as in networks.py."""

    def __init__(self):
        super().__init__()
        self.encoder = nn.Module()
        self.encoder.conv1 = conv3d(1, 16, 5, 2)
        self.encoder.conv2 = conv3d(16, 32, 3, 2)
        self.encoder.conv3 = conv3d(32, 64, 3, 2)
        self.decoder = nn.Module()
        self.decoder.conv1 = conv3d(64, 64, 3)
        self.decoder.conv2 = conv3d(64, 32, 3)
        self.decoder.conv3 = conv3d(32, 16, 5)
        self.conv_qual = conv3d(16, 1, 5)
        self.conv_rot = conv3d(16, 4, 5)
        self.conv_width = conv3d(16, 1, 5)

    def forward(self, x):
        e = self.encoder
        x = F.relu(e.conv3(F.relu(e.conv2(F.relu(e.conv1(x))))))
        d = self.decoder
        x = F.interpolate(F.relu(d.conv1(x)), 10)
        x = F.interpolate(F.relu(d.conv2(x)), 20)
        x = F.interpolate(F.relu(d.conv3(x)), 40)
        return (torch.sigmoid(self.conv_qual(x)), F.normalize(self.conv_rot(x), dim=1),
                self.conv_width(x))


def sampled_outputs(net, grid):
    with torch.no_grad():
        q, r, w = net(torch.from_numpy(grid.reshape(1, 1, N, N, N)))
    chans = np.concatenate([q[0].numpy(), r[0].numpy(), w[0].numpy()]).reshape(6, -1)
    return np.ascontiguousarray(chans[:, ::SAMPLE_STRIDE])


def reference_postprocess(tsdf, qual, rot, width, threshold):
    qual = ndimage.gaussian_filter(qual, sigma=1.0, mode="nearest")
    free = tsdf > 0.5
    material = np.logical_and(1e-3 < tsdf, tsdf < 0.5)
    band = ndimage.binary_dilation(free, iterations=2, mask=np.logical_not(material))
    qual[np.logical_not(band)] = 0.0
    qual[np.logical_or(width < 1.33, width > 9.33)] = 0.0
    processed = qual.copy()
    qual[qual < threshold] = 0.0
    peaks = ndimage.maximum_filter(qual, size=4)
    qual = np.where(qual == peaks, qual, 0.0)
    rows = []
    for i, j, k in np.argwhere(qual):
        rows.append([i, j, k, qual[i, j, k], *rot[:, i, j, k], width[i, j, k]])
    return processed, np.asarray(rows, dtype=np.float64).reshape(-1, 9)


def main():
    torch.manual_seed(0)
    torch.set_num_threads(1)
    net = Net().eval()
    with torch.no_grad():
        # Shift the heads so that the random net predicts grasps the detector keeps (quality above
        # tau_q, widths inside VGN's limits): the registry test then sees some.
        net.conv_qual.bias.fill_(1.5)
        net.conv_width.bias.fill_(5.0)
    state = net.state_dict()
    convert_vgn_weights.save(convert_vgn_weights.convert(state), os.path.join(HERE, "weights.pt"))

    # The C++ test loads the converted file; check it holds exactly these tensors.
    back = torch.load(os.path.join(HERE, "weights.pt"))
    assert all(torch.equal(back[k], v) for k, v in state.items())

    random_grid = lcg_uniform(1, N ** 3)
    real_grid = np.load(os.path.join(HERE, "real_grid.npy")).astype(np.float32).reshape(-1)
    np.save(os.path.join(HERE, "forward_random.npy"), sampled_outputs(net, random_grid))
    np.save(os.path.join(HERE, "forward_real.npy"), sampled_outputs(net, real_grid))

    qual = lcg_uniform(2, N ** 3).reshape(N, N, N)
    rot = (lcg_uniform(3, 4 * N ** 3) - np.float32(0.5)).reshape(4, N, N, N)
    width = (lcg_uniform(4, N ** 3) * np.float32(12.0)).reshape(N, N, N)
    processed, grasps = reference_postprocess(real_grid.reshape(N, N, N), qual, rot, width,
                                              PROCESS_THRESHOLD)
    # Only the voxels process() keeps (the rest are 0): the band of one scene is small.
    kept = np.flatnonzero(processed)
    np.save(os.path.join(HERE, "process_index.npy"), kept.astype(np.int32))
    np.save(os.path.join(HERE, "process_value.npy"), processed.reshape(-1)[kept].astype(np.float32))
    np.save(os.path.join(HERE, "select_reference.npy"), grasps)

    small = collections.OrderedDict(
        (k, state[k]) for k in ("encoder.conv1.weight", "encoder.conv1.bias"))
    torch.save(small, os.path.join(HERE, "ordered_dict.pth"))  # as torch.save(net.state_dict())
    torch.save(dict(small), os.path.join(HERE, "missing_tensor.pt"))
    torch.save({"encoder.conv1.weight": torch.zeros(8, 1, 5, 5, 5),
                "encoder.conv1.bias": torch.zeros(8)}, os.path.join(HERE, "wrong_shape.pt"))
    extra = dict(small)
    extra["decoder.conv4.weight"] = torch.zeros(1)
    torch.save(extra, os.path.join(HERE, "extra_tensor.pt"))
    print(f"make_fixture: {len(grasps)} reference grasps, "
          f"{int(np.count_nonzero(processed))} voxels kept by process()")


if __name__ == "__main__":
    main()
