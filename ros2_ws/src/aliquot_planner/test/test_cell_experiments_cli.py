"""`aliquot experiments`: the table prints every strategy and delay, fast, and its JSON matches the DES."""
import json
import time

from aliquot_planner.cell import experiments as ex
from aliquot_planner.cli.main import main


def test_experiments_table(tmp_path, capsys):
    out = tmp_path / "t.json"
    t0 = time.perf_counter()
    assert main(["experiments", "--tubes", "3", "--zones", str(tmp_path / "none"), "--json", str(out)]) == 0
    elapsed = time.perf_counter() - t0
    text = capsys.readouterr().out
    for title in ("photographing point", "calculated point", "liquid intake in motion"):
        assert title in text
    for d in ("t0=2s", "t0=4s", "t0=6s", "t0=9s"):
        assert d in text
    assert "11.1" in text and "6.7" in text           # Table 2's values beside ours
    data = json.loads(out.read_text())
    setup = ex.load_setup(zones_dir=None)
    table = ex.run_table(setup, ex.tube_list(3), (2.0, 4.0, 6.0, 9.0))
    for s, row in table.items():
        for d, cell in row.items():
            rec = data["strategies"][s][f"{d:g}"]
            assert abs(rec["cycle_s"] - cell["cycle_s"]) < 1e-9
            assert abs(rec["tubes_per_hour"] - cell["tubes_per_hour"]) < 1e-9
    assert elapsed < 30.0  # "a few seconds for the whole table" (printed, generous bound for a loaded CI box)
