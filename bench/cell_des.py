"""Prints how long the discrete-event simulation takes: the whole table (every strategy x 4 delays x N tubes)
under each speed profile, and one offline plan check (guard + contacts) of a two-tube run. Figures only;
nothing is asserted."""
import time

from aliquot_planner.cell import cycle as cy
from aliquot_planner.cell import experiments as ex


def main() -> None:
    ns = len(cy.STRATEGIES)
    for prof in ("section6", "lab"):
        setup = ex.load_setup(zones_dir=None, profile=prof)
        for n in (1, 5, 20):
            tubes = ex.tube_list(n)
            t0 = time.perf_counter()
            ex.run_table(setup, tubes, (2.0, 4.0, 6.0, 9.0))
            dt = time.perf_counter() - t0
            print(f"DES table ({prof}, {ns} strategies x 4 delays), {n:2d} tubes per cell: {dt * 1e3:8.1f} ms "
                  f"({dt / (4 * ns * n) * 1e3:.2f} ms per tube cycle)")
    try:
        from aliquot_planner.cell import plancheck
        from aliquot_planner.config import load_cell_config
        from aliquot_planner.zones.guard import ZoneGuard

        cell = load_cell_config()
        guard = ZoneGuard.load("build/zones", cell)
        t0 = time.perf_counter()
        _, rep = plancheck.check(ex.load_setup(cell=cell).model("motion", 4.0, 2), ex.tube_list(2), cell, guard)
        print(f"plan check, 2 tubes: {time.perf_counter() - t0:.2f} s, {rep.motions} motions, "
              f"{len(rep.refusals)} refusals (cell.yaml layout), least gap {rep.min_gap_m * 1e3:.1f} mm")
    except Exception as exc:  # noqa: BLE001 - the bench prints what it could not measure
        print(f"plan check not measured: {exc}")


if __name__ == "__main__":
    main()
