"""The README's first screen: its measured figures as scripts/readme_figures.py wrote them, plain
sentences, and "seed" only for random seeds."""

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import readme_figures  # noqa: E402

README = (ROOT / "README.md").read_text()


def _first_screen():
    """The README up to its first section, code spans and blocks dropped."""
    text = README[:README.index("\n## ")]
    text = re.sub(r"^    .*$", "", text, flags=re.M)
    return re.sub(r"`[^`]*`", "", text)


def test_the_measured_block_is_what_the_script_writes_from_its_record():
    """Between the markers: the sentence readme_figures.sentence makes of docs/readme-figures.json,
    then the headline table; the record names the machine (cores, CPU model) and the date."""
    m = json.loads((ROOT / "docs" / "readme-figures.json").read_text())
    block = README[README.index(readme_figures.MARK_BEGIN) + len(readme_figures.MARK_BEGIN):
                   README.index(readme_figures.MARK_END)].strip()
    assert block.splitlines()[0] == readme_figures.sentence(m)
    assert "| error | conventional | conventional-encoder | improved |" in block
    assert m["machine"]["cores"] >= 1 and m["machine"]["cpu_model"] and re.fullmatch(r"\d{4}-\d\d-\d\d", m["date"])
    assert readme_figures.rewrite_readme(README, block) == README


def test_first_screen_has_no_nested_parentheses():
    depth, worst = 0, 0
    for c in _first_screen():
        depth += {"(": 1, ")": -1}.get(c, 0)
        worst = max(worst, depth)
    assert worst <= 1 and depth == 0


def test_seed_means_a_random_seed_only():
    """Every "seed" in the README is the random seed: the option, a seed's value, Monte Carlo's
    seeds, the unit's (--unit-seed, unit.seed); the paper is "the paper" or Zhang et al. 2012."""
    allowed = re.compile(r"--seed|--unit-seed|unit\.seed|seed \d|seed N|seeds and|i's seed|SeedSequence\(seed\)|"
                         r"random seed|\(seed, term")
    for line in README.splitlines():
        rest = allowed.sub("", line)
        assert not re.search(r"seed", rest, re.I), line
    assert "Zhang et al. 2012" in _first_screen()
