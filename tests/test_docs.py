"""The documentation runs as written: every code block of docs/ (and the README's
commands) is executed here, and the paper-to-code map is checked against the code,
the tests and the paper."""

from __future__ import annotations

import importlib
import re
import shlex
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAPER = Path("/work/shared/reference/gtc-paper.md")
EXECUTED = ("python", "console", "plot")  # every other code block is refused

_DIRECTIVE = re.compile(r"^(\s*)\.\. (code-block|code|sourcecode|plot)::\s*(\S*)\s*$")


def pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.rst") if "_build" not in p.parts)


def code_blocks(text: str) -> list[tuple[str, str, int]]:
    """(kind, code, line) of each code-block and plot directive, in page order;
    kind is the code-block's language or "plot"."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        m = _DIRECTIVE.match(lines[i])
        i += 1
        if not m:
            continue
        indent, kind = len(m.group(1)), "plot" if m.group(2) == "plot" else m.group(3) or "(no language)"
        # options (":context: ...") then the indented body
        while i < len(lines) and lines[i].strip().startswith(":") and len(lines[i]) - len(lines[i].lstrip()) > indent:
            i += 1
        start, body = i + 1, []
        while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > indent):
            body.append(lines[i])
            i += 1
        out.append((kind, textwrap.dedent("\n".join(body)).strip("\n"), start))
    return out


def commands(code: str) -> list[str]:
    """The commands of a console block: its lines that start with '$ '."""
    return [line[2:].strip() for line in code.splitlines() if line.startswith("$ ")]


def run_command(cmd: str, cwd: Path, robots: dict = None) -> None:
    """A gtc command of a page; `robots` maps a page's robot addresses (franky-sim's
    --hostname) to the simulators this test started for them."""
    argv = shlex.split(cmd)
    for page_address, sim in (robots or {}).items():
        argv = [a.replace(page_address, sim.address) for a in argv]
    assert argv[0] == "gtc", f"{cmd}: only gtc commands run in the docs"
    res = subprocess.run([sys.executable, "-m", "gtc", *argv[1:]], cwd=cwd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, f"{cmd}\n{res.stdout[-2000:]}\n{res.stderr[-3000:]}"


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A fresh folder with the repository's examples/, as the docs build has (docs/conf.py)."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


PAGES = [p for p in pages() if code_blocks(p.read_text())]


def test_every_code_block_is_of_an_executed_kind():
    for page in pages():
        for kind, code, line in code_blocks(page.read_text()):
            assert kind in EXECUTED, f"{page.relative_to(ROOT)}:{line}: a {kind!r} block would not run in the tests"
            assert code.strip(), f"{page.relative_to(ROOT)}:{line}: an empty block"
            if kind == "console":
                assert commands(code), f"{page.relative_to(ROOT)}:{line}: a console block without a '$ ' command"


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_page_code_runs_as_written(page, workdir):
    """A page's blocks run in order, in one namespace, in one folder (a reader's session)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    namespace = {"__name__": "__docs__"}
    robots = {}  # a page's `franky-sim --hostname ADDRESS &`: a simulator of our own, ADDRESS mapped to it
    try:
        for kind, code, line in code_blocks(page.read_text()):
            if kind == "console":
                for cmd in commands(code):
                    if cmd.startswith("franky-sim"):
                        address, sim = start_franky_sim(cmd, workdir)
                        robots[address] = sim
                        continue
                    run_command(cmd, workdir, robots)
            else:
                exec(compile(code, f"{page}:{line}", "exec"), namespace)
                plt.close("all")
    finally:
        for sim in robots.values():
            sim.stop()


def start_franky_sim(cmd: str, workdir: Path):
    """`franky-sim -s mujoco --hostname ADDRESS &` of a page: the simulator runs on a free
    loopback address of this test's own (tests/franky.py); returns (ADDRESS, the
    simulator), so that the page's later commands are pointed at it."""
    pytest.importorskip("franky_sim", reason="franky-sim (gtc[franka]) is not installed")
    from franky import FrankySim

    argv = shlex.split(cmd.rstrip("&"))
    assert argv[:3] == ["franky-sim", "-s", "mujoco"] and argv[3] == "--hostname", f"{cmd}: unexpected franky-sim line"
    return argv[4], FrankySim(workdir)


# the README's command lines (its python blocks run in tests/test_cli_and_docs.py)
README_NOT_RUN = {
    "gtc reproduce --out gtc-report": "the full reproduction is make demo; its --quick form runs in tests/test_reproduce.py",
}


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return [re.sub(r"\s+#.*$", "", m).strip() for m in re.findall(r"^    (gtc [^\n]*)$", text, re.M)]


def test_readme_lists_commands():
    assert len(readme_commands()) >= 5
    assert set(README_NOT_RUN) <= set(readme_commands())


@pytest.mark.parametrize("cmd", [c for c in readme_commands() if c not in README_NOT_RUN])
def test_readme_command_runs(cmd, workdir):
    run_command(cmd, workdir)


# the paper-to-code map -------------------------------------------------------------

def map_rows() -> list[list[str]]:
    """The rows of the list-table of docs/paper_map.rst, each a list of its cells."""
    text = (DOCS / "paper_map.rst").read_text()
    rows = []
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("* - "):
            rows.append([s[4:].replace("\\(", "(")])  # "\(1)": not an enumerated list
        elif s.startswith("- ") and rows:
            rows[-1].append(s[2:])
    return rows[1:]  # the header row


def resolve(name: str):
    """The Python object of a dotted name (module, then attributes)."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(name)


def test_paper_map_names_functions_and_tests_that_exist():
    rows = map_rows()
    assert len(rows) > 40
    n_functions = n_tests = 0
    for row in rows:
        assert len(row) == 4, row
        for name in re.findall(r":py:(?:obj|mod):`([^`]+)`", row[2]):
            resolve(name)  # raises if the map names something that is not there
            n_functions += 1
        for path in re.findall(r"``(cpp/[^`]+)``", row[2]):
            assert (ROOT / path).is_file(), path
        tests = re.findall(r"``(tests/[^`:]+)::(\w+)``", row[3])
        assert tests, f"{row[0]}: no test named"
        for file, name in tests:
            assert re.search(rf"^def {name}\(", (ROOT / file).read_text(), re.M), f"{row[0]}: {file}::{name} does not exist"
            n_tests += 1
    assert n_functions > 40 and n_tests > 40


def test_paper_map_covers_equations_1_to_37():
    """The paper numbers its equations (1)-(37); the next test reads them from the paper."""
    mapped = {item.strip() for row in map_rows() for item in row[0].split(",")}
    assert {f"({n})" for n in range(1, 38)} <= mapped


def test_paper_map_covers_every_numbered_equation_table_proposition_and_remark():
    if not PAPER.is_file():
        pytest.skip(f"the paper is not on this machine ({PAPER})")
    paper = PAPER.read_text()
    equations = {int(n) for n in re.findall(r"\\quad \((\d+)\)", paper)}
    assert equations == set(range(1, 38))  # the parse found the paper's (1)-(37)
    items = {f"({n})" for n in equations}
    items |= {f"Remark {n}" for n in re.findall(r"\*\*Remark (\d+)\.\*\*", paper)}
    items |= {f"Proposition {n}" for n in re.findall(r"\*\*Proposition (\d+)\.\*\*", paper)}
    items |= {f"Table {n}" for n in re.findall(r"\*\*Tab\. (\d+):", paper)}
    mapped = {item.strip() for row in map_rows() for item in row[0].split(",")}
    assert items - mapped == set(), f"not in docs/paper_map.rst: {sorted(items - mapped)}"
    assert {"Remark 5", "Proposition 1", "Table 1"} <= items


# the generated references ----------------------------------------------------------

def test_generated_references():
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import gtc_docs
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    from gtc.simulation import scenario_file as sf

    text = "\n".join(gtc_docs.scenario_keys_rst())
    for key in sf.KEYS:
        assert f"``{key.name}``" in text
    assert gtc_docs.cli_commands() == ["info", "gains", "reproduce", "sweep", "simulate", "run", "compare", "excite", "identify", "replay"]
    assert "--K-eff" in gtc_docs.cli_help(["gains"])
    assert "tau = M(q) qdd_ref" in gtc_docs.header_comment(ROOT / "cpp" / "include" / "gtc" / "controller.hpp")
