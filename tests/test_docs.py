"""The documentation runs as written: every code block of docs/ (and the README's
commands) is executed here, a session's printed output (a block in ``>>>`` form) is
compared with what the code prints, and the paper-to-code map is checked against the
code, the tests and the equation numbers of the paper."""

from __future__ import annotations

import contextlib
import doctest
import importlib
import io
import math
import os
import re
import shlex
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# the paper's numbered items: its equations (1)-(37), Table 1, Proposition 1 and Remarks 1-5
# (the paper itself is not in the repository; a copy, where one is at hand, is compared with this list)
PAPER_ITEMS = ({f"({n})" for n in range(1, 38)} | {"Table 1", "Proposition 1"} | {f"Remark {n}" for n in range(1, 6)})
PAPER = Path(os.environ.get("GTC_PAPER", "/work/shared/reference/gtc-paper.md"))
EXECUTED = ("python", "pycon", "console", "plot")  # every other code block is refused
# a session's printed numbers match the page's to this relative tolerance (and 1e-9 absolute):
# the pages print 3 or 4 significant digits, so another BLAS or compiler stays inside it
REL_TOL = 1e-2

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


_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def same_output(expected: str, got: str, rel: float = REL_TOL) -> bool:
    """The printed text matches: the same words and punctuation (whitespace runs count as
    one space), and every number within `rel` (relative) or 1e-9 (absolute) of the page's."""
    norm = lambda t: " ".join(t.split())
    e, g = norm(expected), norm(got)
    if _NUMBER.sub("#", e) != _NUMBER.sub("#", g):
        return False
    return all(math.isclose(float(a), float(b), rel_tol=rel, abs_tol=1e-9)
               for a, b in zip(_NUMBER.findall(e), _NUMBER.findall(g)))


def is_session(code: str) -> bool:
    """A block in interactive form (pycon, or a plot directive written as a doctest)."""
    return code.lstrip().startswith(">>>")


def run_session(code: str, namespace: dict, where: str) -> int:
    """Run a >>> session statement by statement, as the interpreter would (an expression
    prints its repr), and compare what each prints with the output the page shows.
    Returns the number of outputs compared."""
    compared = 0
    for ex in doctest.DocTestParser().get_examples(code):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(ex.source, where, "single"), namespace)
        got = out.getvalue()
        assert same_output(ex.want, got), f"{where}: {ex.source.strip()!r}\npage shows:\n{ex.want}\nprints:\n{got}"
        compared += bool(ex.want.strip())
    return compared


def test_same_output_compares_words_exactly_and_numbers_to_the_tolerance():
    assert same_output("17.6 mrad, 0.0435 rad/s", "17.61  mrad, 0.04351 rad/s")
    assert not same_output("17.6 mrad", "17.9 mrad")
    assert not same_output("17.6 mrad", "17.6 rad")
    assert same_output("[600. 600.  60.]", "[600. 600. 60.]") and not same_output("[600. 600.]", "[600. 600. 60.]")


def test_a_session_whose_output_differs_fails():
    ns: dict = {}
    assert run_session(">>> print(2 * 3.0)\n6.0\n>>> x = 1\n>>> x + 1\n2\n", ns, "t") == 2
    with pytest.raises(AssertionError, match="page shows"):
        run_session(">>> print(2 * 3.1)\n6.0\n", ns, "t")


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_page_code_runs_as_written(page, workdir):
    """A page's blocks run in order, in one namespace, in one folder (a reader's session);
    a block in >>> form must print what the page shows."""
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
            elif is_session(code):
                run_session(code, namespace, f"{page}:{line}")
                plt.close("all")
            else:
                assert kind != "pycon", f"{page}:{line}: a pycon block must be a >>> session"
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


def test_the_quick_start_checks_printed_numbers():
    """The site's first page has the quick start, and its printed numbers are compared."""
    blocks = [code for _, code, _ in code_blocks((DOCS / "index.rst").read_text()) if is_session(code)]
    assert blocks, "docs/index.rst: no quick start in >>> form"
    wants = [ex.want for ex in doctest.DocTestParser().get_examples(blocks[0]) if ex.want.strip()]
    assert len(wants) >= 2 and all(_NUMBER.search(w) for w in wants[1:])


# the README's command lines (its python blocks run in tests/test_cli_and_docs.py)
README_NOT_RUN = {
    "gtc reproduce --out gtc-report": "the full reproduction is make demo; its --quick form runs in tests/test_reproduce.py",
    "gtc run examples/fr3_tracking.toml --robot-ip 127.0.0.2 --out out/fr3":
        "needs a robot: docs/tutorials/franka_fr3.rst runs it against a franky-sim of its own",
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


def test_paper_map_covers_every_numbered_equation_table_proposition_and_remark():
    mapped = {item.strip() for row in map_rows() for item in row[0].split(",")}
    assert PAPER_ITEMS - mapped == set(), f"not in docs/paper_map.rst: {sorted(PAPER_ITEMS - mapped)}"


def test_paper_items_are_the_papers_numbered_items():
    """PAPER_ITEMS against a copy of the paper (GTC_PAPER, or the project's reference copy)."""
    if not PAPER.is_file():
        pytest.skip(f"no copy of the paper at {PAPER} (set GTC_PAPER); the map is checked against PAPER_ITEMS")
    paper = PAPER.read_text()
    items = {f"({n})" for n in re.findall(r"\\quad \((\d+)\)", paper)}
    items |= {f"Remark {n}" for n in re.findall(r"\*\*Remark (\d+)\.\*\*", paper)}
    items |= {f"Proposition {n}" for n in re.findall(r"\*\*Proposition (\d+)\.\*\*", paper)}
    items |= {f"Table {n}" for n in re.findall(r"\*\*Tab\. (\d+):", paper)}
    assert items == PAPER_ITEMS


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


def test_the_readme_quick_start_is_the_site_s():
    """The README's quick start is the site's first session, line for line, and the output
    its comments quote is the output the site shows (which the session test checks)."""
    readme = (ROOT / "README.md").read_text()
    code = re.search(r"## Quick start.*?```python\n(.*?)```", readme, re.S).group(1)
    session = next(c for _, c, _ in code_blocks((DOCS / "index.rst").read_text()) if is_session(c))
    examples = doctest.DocTestParser().get_examples(session)

    def bare(line: str) -> str:  # a line without its comment
        return re.sub(r"(^|\s+)#.*$", "", line).strip()

    site = [bare(ex.source) for ex in examples]
    site = [("print(" + s + ")" if s == "ctrl.certificate" else s) for s in site]  # the REPL's repr, printed
    assert [bare(line) for line in code.splitlines() if bare(line)] == site
    quoted = [m.strip() for m in re.findall(r"#\s*(.*)$", code, re.M)]
    for ex in examples:
        want = ex.want.strip().strip("'")
        if want:
            assert any(same_output(want, q) for q in quoted), f"the README does not quote the site's output {want!r}"


def test_every_example_file_is_named_on_a_page():
    """A reader finds every example from the site: each file of examples/ is named on a page."""
    text = "\n".join(p.read_text() for p in pages())
    files = [p.relative_to(ROOT).as_posix() for p in sorted((ROOT / "examples").rglob("*"))
             if p.is_file() and "__pycache__" not in p.parts]
    assert files
    assert [f for f in files if f not in text] == []


@pytest.mark.parametrize("name", ["Robot", "Scenario", "PlantSpec", "Result"])
def test_api_class_docstrings_have_parameters_and_an_example_that_prints_what_it_shows(name, workdir):
    """The API pages of the four central classes: numpy-style sections, and an example
    whose printed output is checked like a page's session."""
    import inspect

    import gtc

    doc = inspect.getdoc(getattr(gtc, name))
    for section in ("Parameters", "Examples"):
        assert re.search(rf"^{section}\n-+$", doc, re.M), f"gtc.{name}: no {section} section"
    example = doc[doc.index("Examples\n"):]
    assert run_session(example[example.index(">>>"):], {}, f"gtc.{name}") >= 1
