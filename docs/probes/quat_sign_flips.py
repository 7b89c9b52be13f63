"""Issue 46's count of quaternion sign flips in the thesis' Lift observation set: a quaternion and
its negative are the same rotation, and robosuite's `mat2quat` keeps w >= 0, so where w is near 0
a small rotation can flip the sign of all four dims from one step to the next. A flip is a jump
of the input that carries no change of the state; a critic must learn to ignore it.

    .venv/bin/python docs/probes/quat_sign_flips.py [DATASET]   # default lift-mh (generated)

Prints, per quaternion key of the thesis' set: consecutive demo steps whose quaternions have a
negative dot product (a sign flip), the demos with at least one, and the median |w|.
"""

import sys

import numpy as np

from harness.data.datasets import load_demonstrations
from harness.data.demos import resolve_dataset
from harness.data.obs_from_states import with_obs_keys
from harness.env.observations import preset_keys

QUAT_KEYS = ("robot0_eef_quat", "cube_quat", "cube_to_robot0_eef_quat")
WIDTHS = {"cube_pos": 3, "gripper_to_cube_pos": 3} | dict.fromkeys(QUAT_KEYS, 4)


def main(dataset: str) -> None:
    keys = preset_keys("thesis", "lift")
    path = with_obs_keys(resolve_dataset(dataset, None, 0), keys)
    demos = load_demonstrations(path, keys)
    obs, lengths = demos.transitions.obs, demos.demo_lengths
    assert obs.shape[1] == sum(WIDTHS[k] for k in keys), "the thesis' Lift set has changed"
    start = {k: sum(WIDTHS[j] for j in keys[: keys.index(k)]) for k in keys}
    ends = np.cumsum(lengths)
    print(f"{dataset}: {len(lengths)} demos, {int(ends[-1])} steps ({path.name})")
    head = ("flips", "of steps", "share", "demos", "median |w|")
    print(f"{'key':26s} " + " ".join(f"{h:>{w}s}" for h, w in zip(head, (6, 9, 7, 6, 11))))
    for key in QUAT_KEYS:
        q = obs[:, start[key] : start[key] + 4]
        flips, pairs, demos_with = 0, 0, 0
        for end, n in zip(ends, lengths):
            d = q[end - n : end]
            neg = int(((d[1:] * d[:-1]).sum(axis=1) < 0).sum())
            flips, pairs, demos_with = flips + neg, pairs + n - 1, demos_with + (neg > 0)
        w = float(np.median(np.abs(q[:, 3])))  # xyzw
        print(f"{key:26s} {flips:6d} {pairs:9d} {flips / pairs:7.2%} {demos_with:6d} {w:11.3f}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "lift-mh")
