#!/usr/bin/python3
"""scripts/param-curves on a made-up results database: the means per value, the paired
difference of the highest and lowest value on the same seeds, and the exact sign test (10 pairs,
all higher: p = 2 / 2^10) and Wilcoxon signed-rank p computed by hand."""
import math
import os
import sqlite3
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "..", "..", "scripts", "param-curves")


def main():
    with tempfile.TemporaryDirectory() as tmp:
        db = os.path.join(tmp, "results.sqlite")
        con = sqlite3.connect(db)
        con.execute("CREATE TABLE runs(seed INTEGER, variant TEXT, status TEXT, p_scenario TEXT, "
                    "p_hypotheses_politeness TEXT, m_x REAL)")
        for seed in range(1, 11):
            for pol, add in (("0", 0.0), ("1", 0.5), ("2", float(seed))):
                con.execute("INSERT INTO runs VALUES (?, 'game', 'ok', 'a', ?, ?)",
                            (seed, pol, 1.0 + add))
        con.execute("INSERT INTO runs VALUES (11, 'game', 'failed', 'a', '2', 99.0)")  # left out
        con.commit()
        con.close()
        out = os.path.join(tmp, "out")
        r = subprocess.run([SCRIPT, db, "--param", "hypotheses.politeness", "--by", "scenario",
                            "--metrics", "x", "--out", out], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"param-curves failed: {r.stderr}")
        md = open(os.path.join(out, "curves.md")).read()
        row = [l for l in md.splitlines() if l.startswith("| a |")]
        assert len(row) == 1, md
        cells = [c.strip() for c in row[0].strip("|").split("|")]
        # value 0: mean 1, value 1: 1.5, value 2: 1 + mean(1..10) = 6.5; 10 pairs, diff mean 5.5.
        assert cells[1].startswith("1 ["), cells
        assert cells[2].startswith("1.5 ["), cells
        assert cells[3].startswith("6.5 ["), cells
        assert cells[4] == "10", cells
        assert cells[5].startswith("5.5 ["), cells
        sign_p = 2 / 2 ** 10
        assert cells[6] == f"{sign_p:.3g}", (cells[6], sign_p)
        # Wilcoxon: differences 1..10, all positive: W = 55, mu = 27.5, sd = sqrt(10*11*21/24).
        z = (55 - 27.5 - 0.5) / math.sqrt(10 * 11 * 21 / 24)
        assert cells[7] == f"{math.erfc(z / math.sqrt(2)):.3g}", (cells[7], z)
    print("param-curves: ok")


if __name__ == "__main__":
    main()
