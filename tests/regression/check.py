#!/usr/bin/python3
"""Runs a regression scene and compares its closing figures with the stored answers.

usage: check.py DILATANCY_SIM WORKDIR [--update]
"""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
KEYS = ["rest_height", "mean_delta", "mean_delta_error", "energy_residual", "dissipated", "steps"]
TOLERANCE = 1e-9  # relative; see the note in the answer file


def main(argv):
    tool, work = argv[1], argv[2]
    update = "--update" in argv
    os.makedirs(work, exist_ok=True)
    failed = 0
    for name in sorted(os.listdir(os.path.join(HERE, "answers"))):
        answer_file = os.path.join(HERE, "answers", name)
        answers = json.load(open(answer_file))
        scene = os.path.join(HERE, answers["scene"])
        out = os.path.join(work, name.replace(".json", ".h5"))
        result = subprocess.run([tool, "run", scene, "--out", out, "--json", "--quiet"],
                                capture_output=True, text=True)
        if result.returncode != 0:
            print(f"FAIL {name}: exit {result.returncode}: {result.stderr.strip()}")
            failed += 1
            continue
        got = json.loads(result.stdout)
        if update:
            for k in KEYS:
                answers[k] = got[k]
            with open(answer_file, "w") as f:
                json.dump(answers, f, indent=2)
                f.write("\n")
            print(f"updated {name}")
            continue
        for k in KEYS:
            want, have = answers[k], got[k]
            if abs(have - want) > TOLERANCE * max(abs(want), 1e-300):
                print(f"FAIL {name}: {k} = {have!r}, stored answer {want!r}")
                failed += 1
            else:
                print(f"ok   {name}: {k} = {have!r}")
    print(f"regression: {len(KEYS) * len(os.listdir(os.path.join(HERE, 'answers'))) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
