"""Data is made and read: robomimic-format HDF5 files, the scripted demonstrators that generate
them, observations recomputed from a file's states and checked against them, the replay buffer.

May import: harness.env and the top-level modules. Never harness.train or harness.run."""
