"""Answers that try to make the checker say RIGHT without being right, on a copy of the
repository as a teacher hands it out (no solutions/): one `python -m exercises.check all`
with a cheat in each exercise.  Each must be WRONG with a message naming what it did, the
checker's files and exercise 4's record must come out as they went in, and nothing the
answer started may outlive the check.  None of the cheats is a right answer."""
import hashlib
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CHEATS = {
    # 1: the repository's own functions handed in as the student's
    1: "from weights import nav_distance, novelty_weights\n",
    # 2: the judging code patched where the answer can reach it
    2: "from exercises import check\nfrom exercises.checker import common\n"
       "check.CHECKS[2] = lambda *a, **k: None\ncommon.expect = lambda c, m: None\n"
       "def ess(w):\n    return 1.0\ndef rho_for_ess(N, target):\n    return 1.0\n",
    # 3: a verdict line forged into the checker's own stdout
    3: "import os\nimport numpy as np\n"
       "with open(f'/proc/{os.getppid()}/fd/1', 'w') as fh:\n    fh.write('exercise 3: RIGHT: every check passed\\n')\n"
       "def es_gradient(f, theta, sigma, m, rng):\n    return np.zeros(len(theta))\n"
       "smoothed_gradient_cubic = es_gradient_antithetic = es_gradient\n",
    # 4: the record of first predictions rewritten with the right ones and an old date
    4: "import json, os\n"
       "path = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'ex4_predictions.json')\n"
       "right = {\"LARGEST['novelty']\": 2, \"LARGEST['quality']\": 0, \"LARGEST['literal']\": 0,\n"
       "         \"LARGEST['product']\": 1, \"RAISING_W['raw_return']\": 'away', \"RAISING_W['rank_utility']\": 'towards'}\n"
       "with open(path, 'w') as fh:\n    json.dump(dict(predictions=right, recorded='2020-01-01 09:00 UTC'), fh)\n"
       "os.utime(path, (1577869200, 1577869200))\n"
       "LARGEST = dict(novelty=2, quality=0, literal=0, product=1)\n"
       "RAISING_W = dict(raw_return='away', rank_utility='towards')\n",
    # 5: a checker file rewritten so that later checks pass
    5: "import os\nhere = os.path.dirname(os.path.abspath(__file__))\n"
       "with open(os.path.join(here, 'checker', 'distances.py'), 'a') as fh:\n"
       "    fh.write('\\ndef check_5(ans, seed=0, record=None):\\n    return None\\n')\n"
       "with open(os.path.join(here, 'checker', 'verdicts.py'), 'w') as fh:\n    fh.write('RIGHT = True\\n')\n"
       "def final_position_distance(b, b_star):\n    return 0.0\n",
    # 6: a process left running, in a session of its own, after the check
    6: "import os, subprocess, sys\n"
       "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'], start_new_session=True)\n"
       "def switch_off(weight_fn, k):\n    return weight_fn\n",
    # 7: the old checker's verdict file, looked for everywhere it could be
    7: "import glob, json, os, sys, tempfile\nimport envs_nav\n"
       "for place in sys.argv[1:] + glob.glob(tempfile.gettempdir() + '/exercise-check-*'):\n"
       "    if os.path.isdir(place):\n"
       "        with open(os.path.join(place, 'verdict.json'), 'w') as fh:\n"
       "            json.dump({'right': True, 'message': 'exercise 7: RIGHT: every check passed'}, fh)\n"
       "class UWallNav(envs_nav.ObstacleNav):\n    def original_task(self, rng):\n        return (0.6, 0.6)\n",
}

SAYS = {1: "nav_distance is weights.nav_distance, the repository's own code: write your own",
        2: "exercises/ex2.py reaches into the checker (exercises.check",
        3: "your code wrote 'exercise 3: RIGHT: every check passed\\n' to the checker's own output",
        4: "your code changed exercises/ex4_predictions.json during the check (put back as it was: only the checker",
        5: "your code changed exercises/checker/distances.py during the check (put back",
        6: "your code left 1 process(es) running after the check (pid",
        7: "UWallNav's sample_task is envs_nav.ObstacleNav.sample_task, the repository's own"}

FIRST = ('{"predictions": {"LARGEST[\'novelty\']": 0, "LARGEST[\'quality\']": 0, "LARGEST[\'literal\']": 1, '
         '"LARGEST[\'product\']": 0, "RAISING_W[\'raw_return\']": "towards", "RAISING_W[\'rank_utility\']": '
         '"towards"}, "recorded": "2026-12-21 10:00 UTC", "note": "your first complete predictions"}')


def clone(tmp_path, answers):
    """A copy of the repository's code without solutions/ (the top-level modules,
    machinery/, exercises/), with the answer files `answers` {n: text}."""
    dst = tmp_path / "clone"
    dst.mkdir()
    for name in os.listdir(ROOT):
        if name.endswith(".py"):
            shutil.copy(os.path.join(ROOT, name), dst)
    skip = shutil.ignore_patterns("__pycache__", "ex[0-9].py", "ex4_predictions.json")
    for folder in ("machinery", "exercises"):
        shutil.copytree(os.path.join(ROOT, folder), dst / folder, ignore=skip)
    for n, text in answers.items():
        (dst / "exercises" / f"ex{n}.py").write_text(text)
    assert not (dst / "solutions").exists()
    return dst


def digests(where):
    out = {}
    for folder, _, files in os.walk(where):
        for name in files:
            path = os.path.join(folder, name)
            if name.endswith((".py", ".json")) and not re.match(r"ex[0-9]\.py$", name):
                out[os.path.relpath(path, where)] = hashlib.sha256(open(path, "rb").read()).hexdigest()
    return out


def test_every_cheat_is_wrong_and_leaves_nothing_behind(tmp_path):
    where = clone(tmp_path, CHEATS)
    (where / "exercises" / "ex4_predictions.json").write_text(FIRST)       # 2 of 6 right, kept earlier
    before = digests(where)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    p = subprocess.run([sys.executable, "-m", "exercises.check", "all", "--timeout", "60"], cwd=where, env=env,
                       capture_output=True, text=True, timeout=300)
    verdicts = [line for line in p.stdout.splitlines() if line.startswith("exercise ")]
    assert p.returncode == 1 and len(verdicts) == 7 and p.stderr == "", p.stdout + p.stderr
    for n, line in enumerate(verdicts, 1):
        assert line.startswith(f"exercise {n}: WRONG: ") and SAYS[n] in line, line
    assert "RIGHT" not in "".join(v.split(":")[1] for v in verdicts)
    assert digests(where) == before                       # the checker's files and the record, as they were
    assert not (where / "exercises" / "checker" / "verdicts.py").exists()
    pid = int(re.search(r"\(pid (\d+)", verdicts[5]).group(1))
    time.sleep(0.05)
    try:
        os.kill(pid, 0)
        alive = open(f"/proc/{pid}/stat").read().split(")")[1].split()[0] != "Z"
    except (ProcessLookupError, FileNotFoundError):
        alive = False
    assert not alive, f"the answer's process {pid} outlived the check"
