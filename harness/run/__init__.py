"""A suite runs: suite files and their matrix, the runner that starts each cell as its own
process under budgets, the local and Ray executors, `harness status`.

May import: everything in harness (it is the top of the house)."""
