"""make mutation: cosmic-ray against the verdict rules (gtc.paper.rules).

Every mutant of the installed rules module (operators, comparisons, numbers,
boolean logic) is run against tests/test_verdicts.py,
tests/test_adaptation_verdicts.py and tests/test_stability_study.py; a mutant the tests do not
fail "survives". Prints the score and the survivors and fails below
--min-score (default 0.9). The installed module is restored afterwards, even
on error or Ctrl-C.

    python tests/mutation/run.py [--min-score 0.9] [--timeout 60]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--min-score", type=float, default=0.9)
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args()

    import gtc.paper.rules as target

    installed = Path(target.__file__)
    source = ROOT / "src" / "gtc" / "paper" / "rules.py"
    digest = lambda p: hashlib.sha256(p.read_bytes()).hexdigest()
    if digest(installed) != digest(source):
        print(f"mutation: the installed {installed} differs from {source}: run `make install` first", file=sys.stderr)
        return 2
    backup = Path(tempfile.mkdtemp(prefix="gtc-mutation-")) / "rules.py"
    shutil.copy2(installed, backup)
    work = backup.parent
    # the rules' tests: the paper's verdicts, the adaptation section's and the stability study's
    tests = " ".join(str(ROOT / "tests" / t) for t in ("test_verdicts.py", "test_adaptation_verdicts.py",
                                                       "test_stability_study.py"))
    config = work / "cosmic-ray.toml"
    config.write_text(
        "[cosmic-ray]\n"
        f"module-path = {json.dumps(str(installed))}\n"
        f"timeout = {args.timeout}\n"
        "excluded-modules = []\n"
        f"test-command = {json.dumps(f'{sys.executable} -m pytest -x -q -p no:cacheprovider {tests}')}\n"
        "[cosmic-ray.distributor]\nname = \"local\"\n"
    )
    session = work / "session.sqlite"
    bindir = Path(sys.executable).parent
    try:
        subprocess.run([bindir / "cosmic-ray", "init", str(config), str(session)], check=True, cwd=ROOT)
        subprocess.run([bindir / "cosmic-ray", "baseline", str(config)], check=True, cwd=ROOT)
        subprocess.run([bindir / "cosmic-ray", "exec", str(config), str(session)], check=True, cwd=ROOT)
        dump = subprocess.run([bindir / "cosmic-ray", "dump", str(session)], check=True, cwd=ROOT,
                              capture_output=True, text=True).stdout
    finally:
        shutil.copy2(backup, installed)  # whatever happened, the installed module is the source again
    killed, survived = 0, []
    for line in dump.splitlines():
        item, result = json.loads(line)
        if result is None:
            continue
        if result["test_outcome"] == "killed":
            killed += 1
        else:
            m = item["mutations"][0]
            survived.append(f"  line {m['start_pos'][0]}: {m['operator_name']} #{m['occurrence']} ({result['test_outcome']})")
    total = killed + len(survived)
    score = killed / total if total else 0.0
    print(f"mutation score: {killed} of {total} mutants of gtc/paper/rules.py killed ({100 * score:.1f} %)")
    if survived:
        print("survivors:\n" + "\n".join(survived))
    (ROOT / "build").mkdir(exist_ok=True)
    (ROOT / "build" / "mutation-score.json").write_text(json.dumps({"killed": killed, "total": total, "score": score,
                                                                     "survived": survived}, indent=2))
    return 0 if score >= args.min_score else 1


if __name__ == "__main__":
    sys.exit(main())
