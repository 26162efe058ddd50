"""perseed.py DIR ...: each folder's L1 / L2 mean success per test seed (variation means)."""
import json, sys
from collections import defaultdict
for d in sys.argv[1:]:
    rates = defaultdict(list)
    for line in open(f"{d}/results.jsonl"):
        r = json.loads(line)
        rates[(r["seed"], r["level"])].append(r["successes"] / r["episodes"])
    print(d, " ".join(f"{s}/{lvl}={100*sum(v)/len(v):.1f}({len(v)})" for (s, lvl), v in sorted(rates.items())))
