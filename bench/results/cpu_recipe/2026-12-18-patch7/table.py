"""Per-variation success (%) of evaluation folders side by side, with level means: table.py NAME=DIR ..."""
import json, sys
from pathlib import Path
cols = [a.split("=", 1) for a in sys.argv[1:]]
data, order, levels = {}, [], {}
for name, d in cols:
    for line in Path(d, "results.jsonl").read_text().splitlines():
        r = json.loads(line)
        v = r["variation_id"]
        if v not in order: order.append(v)
        levels[v] = r["level"]
        s = data.setdefault((name, v), [0, 0]); s[0] += r["successes"]; s[1] += r["episodes"]
print("| variation | level | " + " | ".join(n for n, _ in cols) + " |")
print("|---|---|" + "---:|" * len(cols))
for v in order:
    print(f"| {v} | {levels[v]} | " + " | ".join(f"{100*data[(n,v)][0]/data[(n,v)][1]:.0f}" if (n, v) in data else "-" for n, _ in cols) + " |")
for lvl in dict.fromkeys(levels.values()):
    vs = [v for v in order if levels[v] == lvl]
    cells = []
    for n, _ in cols:
        rates = [data[(n, v)][0] / data[(n, v)][1] for v in vs if (n, v) in data]
        eps = sum(data[(n, v)][1] for v in vs if (n, v) in data)
        cells.append(f"**{100*sum(rates)/len(rates):.1f}** ({eps} ep.)" if rates else "-")
    print(f"| **{lvl} ({len(vs)})** | {lvl} | " + " | ".join(cells) + " |")
