#!/usr/bin/python3
"""The LDI (Tulsiani et al. 2018) split of KITTI raw as the thesis code draws it (SPEC §2).

The 28 city sequences in the order of the thesis code's raw_city_sequences(), shuffled by
numpy.random.RandomState(0).shuffle, then train = first round(0.7 * 28) = 20, val = next
round(0.15 * 28) = 4, test = the rest. Prints the three lists in the form that
include/parallax/vision/kitti_splits.hpp ships, so the header can be checked against numpy.
Run: /usr/bin/python3 scripts/make_ldi_split.py
"""
import numpy as np

SEQUENCES = [
    "2011_09_26_drive_0001", "2011_09_26_drive_0002", "2011_09_26_drive_0005", "2011_09_26_drive_0009",
    "2011_09_26_drive_0011", "2011_09_26_drive_0013", "2011_09_26_drive_0014", "2011_09_26_drive_0017",
    "2011_09_26_drive_0018", "2011_09_26_drive_0048", "2011_09_26_drive_0051", "2011_09_26_drive_0056",
    "2011_09_26_drive_0057", "2011_09_26_drive_0059", "2011_09_26_drive_0060", "2011_09_26_drive_0084",
    "2011_09_26_drive_0091", "2011_09_26_drive_0093", "2011_09_26_drive_0095", "2011_09_26_drive_0096",
    "2011_09_26_drive_0104", "2011_09_26_drive_0106", "2011_09_26_drive_0113", "2011_09_26_drive_0117",
    "2011_09_28_drive_0001", "2011_09_28_drive_0002", "2011_09_29_drive_0026", "2011_09_29_drive_0071",
]

names = list(SEQUENCES)
np.random.RandomState(0).shuffle(names)
n_train, n_val = int(round(0.7 * len(names))), int(round(0.15 * len(names)))
for split, part in (("train", names[:n_train]), ("val", names[n_train:n_train + n_val]), ("test", names[n_train + n_val:])):
    print(split, len(part))
    print(",\n".join('    "%s"' % s for s in part))
