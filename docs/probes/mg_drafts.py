"""The mg drafts of issue 45 (docs/datasets.md, "lift-mg drafts"): version 4's lift-mg with its
checkpoints made worse in five ways, written to OUT, with each checkpoint's success printed.

    .venv/bin/python docs/probes/mg_drafts.py a 500 /tmp/mg-a.hdf5   # DRAFT (a..e), rollouts, OUT
    .venv/bin/harness train docs/probes/mg_draft_bc.yaml --out /tmp/mg-a-bc   # BC on /tmp/mg-a.hdf5

a: the first checkpoint is the run's start (skill 0, not 1/5), the gripper carries the policy's
   action noise too, and each checkpoint misjudges the grasp by its own fixed offset;
b: a, and the first two checkpoints reach the cube and hover there, never grasping (an early
   checkpoint of a run on the dense reward: the reaching term learned, the grasp not yet);
c: b with those two hovering steadily (action noise 0.1);
d: a, the first two closing the gripper in the air 4 / 2.5 cm above the cube's centre (steady);
e: d at 5.5 / 4.5 cm (above the cube's top: every such grasp misses).
"""

import sys

import numpy as np

import harness.data.demos as d
from harness.data.datasets import write_dataset

DRAFTS = ("a", "b", "c", "d", "e")
GOLDEN = np.pi * (3 - np.sqrt(5))  # each checkpoint's offset points its own way
AIR = {"d": (0.04, 0.025), "e": (0.055, 0.045)}


def main(draft: str, n: int, out: str) -> None:
    assert draft in DRAFTS, f"draft is one of {DRAFTS}"
    offsets: dict[str, tuple[np.ndarray, float]] = {}

    def style(index: int, count: int) -> d.Style:
        skill = index / (count - 1)
        steady = draft in ("c", "d", "e") and index < 2
        s = d.Style(
            f"checkpoint_{index}",
            speed=0.6 + 0.4 * skill,
            gain=6.0 + 4.0 * skill,
            noise=0.1 if steady else 0.05 + 0.9 * (1.0 - skill) ** 2,
            grasp_error=0.05 * (1.0 - skill),
            aim_error=0.02 * (1.0 - skill),
        )
        mag = 0.03 * (1 - skill)
        offsets[s.name] = (mag * np.r_[np.cos(GOLDEN * index), np.sin(GOLDEN * index)], s.noise)
        return s

    init, act = d.ScriptedPicker.__init__, d.ScriptedPicker.act

    def draft_init(self, task, st, rng):
        init(self, task, st, rng)
        self.grasp_offset = self.grasp_offset + offsets[st.name][0]

    def draft_act(self):
        index = int(self.style.name.split("_")[1])
        if draft in AIR and index < 2 and self.phase == "descend":
            obs = self.task.obs_dict
            if obs["robot0_eef_pos"][2] - obs["cube_pos"][2] < AIR[draft][index]:
                self.phase, self.phase_t = "grasp", 0  # closes in the air
        a = act(self)
        if draft in ("b", "c") and index < 2 and self.phase == "grasp":
            self.phase, self.phase_t = "descend", 0  # reaches, never grasps
        a[6] = float(np.clip(a[6] + self.rng.normal(0.0, offsets[self.style.name][1]), -1, 1))
        return a

    d.checkpoint_style = style
    d.ScriptedPicker.__init__, d.ScriptedPicker.act = draft_init, draft_act
    eps, env_args, attrs = d.generate("lift-mg", n, 0)
    write_dataset(
        out, eps, env_args, attrs, d.filter_masks("mg", [e.attrs["operator"] for e in eps], 0)
    )
    by: dict[str, list[bool]] = {}
    for e in eps:
        by.setdefault(str(e.attrs["operator"]), []).append(bool(e.rewards.max() > 0))
    rates = ", ".join(f"{k} {np.mean(v):.0%}" for k, v in by.items())
    print(f"draft {draft}: {rates}; all {np.mean([x for v in by.values() for x in v]):.1%}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3])
