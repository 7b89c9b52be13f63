"""The README and docs/ as a reader uses them: the README's config loads as it stands, and every
relative link of the README and of docs/*.md names a file that exists (a page moved or renamed
breaks this test, not a reader's click)."""

import re
from pathlib import Path

import pytest

from harness.train.cell_config import load_config

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_the_readmes_config_loads_strictly_as_it_stands(tmp_path):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## One cell\n\n```yaml\n(.*?)```", text, re.S).group(1)
    assert len(block.splitlines()) <= 10
    path = tmp_path / "mine.yaml"
    path.write_text(block)
    cfg = load_config(path)  # strict: a key renamed in the code fails here
    assert (cfg.algorithm, cfg.dataset, cfg.learner) == ("ubtd3", "lift-mh", {"k_state": 2.0})
    assert cfg.task.obs_keys == "thesis" and cfg.budget.env_steps == 100_000


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_names_a_file_that_exists(page):
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text())
    local = [link for link in links if not re.match(r"[a-z]+:", link)]
    missing = [link for link in local if not (page.parent / link).exists()]
    assert not missing, f"{page.name}: {missing}"
