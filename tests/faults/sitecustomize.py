"""Fault injection for the runner's reliability tests, loaded only when a test puts this folder
on PYTHONPATH. A cell whose seed is 101 raises, 102 hangs, 103 allocates memory without bound."""

import os

if os.environ.get("HARNESS_FAULTS") == "1":
    import harness.train.training as training

    _run = training.Trainer.run

    def run(self):
        seed = self.cfg.seed
        if seed == 101:
            raise RuntimeError("injected failure")
        if seed == 102:
            import time

            while True:
                time.sleep(1)
        if seed == 103:
            import numpy as np

            hog = []
            while True:
                hog.append(np.ones(50_000_000 // 8))  # 50 MB a step, touched
        return _run(self)

    training.Trainer.run = run

if os.environ.get("HARNESS_DEMOS_GATE"):  # `harness demos make` waits until this file exists
    import harness.data.demos as demos

    _make_dataset = demos.make_dataset

    def make_dataset(*args, **kwargs):
        import time

        print("  waiting at the test's gate", flush=True)
        while not os.path.exists(os.environ["HARNESS_DEMOS_GATE"]):
            time.sleep(0.05)
        return _make_dataset(*args, **kwargs)

    demos.make_dataset = make_dataset
