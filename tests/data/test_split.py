import json

import pytest

from clap_core.data.split import split_episode_files


def _index(root, counts: dict[str, int]) -> list[str]:
    rows = [{"id": v, "seed": s, "file": f"episodes/{v}/seed{s:06d}.npz"} for v, n in counts.items() for s in range(n)]
    (root / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return [r["file"] for r in rows]


def test_split_holds_out_whole_episodes_spread_over_variations(tmp_path):
    files = _index(tmp_path, {"push_button+0": 10, "open_drawer+0": 10, "close_jar+0": 4})
    train, val = split_episode_files(tmp_path, 0.25, seed=0)
    assert sorted(train + val) == sorted(files) and not set(train) & set(val)
    assert len(val) == 6
    assert {f.split("/")[1] for f in val} == {"push_button+0", "open_drawer+0", "close_jar+0"}
    assert (train, val) == split_episode_files(tmp_path, 0.25, seed=0)
    assert val != split_episode_files(tmp_path, 0.25, seed=1)[1]


@pytest.mark.parametrize("counts, fraction, n_val", [({"a+0": 2}, 0.1, 1), ({"a+0": 1}, 0.5, 0), ({"a+0": 5}, 0.0, 0),
                                                      ({"a+0": 3}, 0.9, 2)])
def test_split_keeps_at_least_one_episode_on_each_side_when_it_can(tmp_path, counts, fraction, n_val):
    _index(tmp_path, counts)
    train, val = split_episode_files(tmp_path, fraction, seed=0)
    assert len(val) == n_val and len(train) == sum(counts.values()) - n_val
