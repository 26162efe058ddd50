"""Per-variation success (%) of evaluation folders side by side, with level means over all seeds and per
seed: table.py NAME=DIR[,DIR...] ... (a name's folders together: an evaluation split by level)"""
import json, sys
from pathlib import Path
cols = [a.split("=", 1) for a in sys.argv[1:]]
data, order, levels, seeds = {}, [], {}, set()
for name, dirs in cols:
    for line in (line for d in dirs.split(",") for line in Path(d, "results.jsonl").read_text().splitlines()):
        r = json.loads(line)
        v = r["variation_id"]
        if v not in order: order.append(v)
        levels[v] = r["level"]
        seeds.add(r["seed"])
        for key in ((name, v), (name, v, r["seed"])):
            s = data.setdefault(key, [0, 0]); s[0] += r["successes"]; s[1] += r["episodes"]


def level_mean(name, lvl, *seed):
    rates = [data[(name, v, *seed)][0] / data[(name, v, *seed)][1] for v in order
             if levels[v] == lvl and (name, v, *seed) in data]
    return 100 * sum(rates) / len(rates) if rates else None


print("| variation | level | " + " | ".join(n for n, _ in cols) + " |")
print("|---|---|" + "---:|" * len(cols))
for v in order:
    print(f"| {v} | {levels[v]} | " + " | ".join(f"{100*data[(n,v)][0]/data[(n,v)][1]:.0f}" if (n, v) in data else "-" for n, _ in cols) + " |")
lvls = list(dict.fromkeys(levels.values()))
for lvl in lvls:
    n_vars = sum(levels[v] == lvl for v in order)
    cells = []
    for n, _ in cols:
        mean = level_mean(n, lvl)
        eps = sum(data[(n, v)][1] for v in order if levels[v] == lvl and (n, v) in data)
        cells.append(f"**{mean:.1f}** ({eps} ep.)" if mean is not None else "-")
    print(f"| **{lvl} ({n_vars})** | {lvl} | " + " | ".join(cells) + " |")
for seed in sorted(seeds):
    cells = [" / ".join(f"{m:.1f}" if (m := level_mean(n, lvl, seed)) is not None else "-" for lvl in lvls) for n, _ in cols]
    print(f"| {' / '.join(lvls)}, seed {seed} | | " + " | ".join(cells) + " |")
