# The smallest game program of the process kind, for dca-bench-process: goals from the seed.
import json
import sys

for line in sys.stdin:
    r = json.loads(line)
    s = r["seed"]
    sys.stdout.write(json.dumps({"id": r["id"], "goals_for": s % 3, "goals_against": s // 3 % 3}) + "\n")
    sys.stdout.flush()
