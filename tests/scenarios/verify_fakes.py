"""A stand-in for one verify run (no rendering): misses the fire at seeds 1 and 4 of
``paper_field_test``; ``lossy_network`` raises at seed 5."""

from pathlib import Path


def fake_run(path, quick, seed, overrides):
    name = Path(path).stem
    if name == "lossy_network" and seed == 5:
        raise RuntimeError(f"seed {seed} always fails")
    missed = int(name == "paper_field_test" and seed in (1, 4))
    return {
        "alarms_raised": 1,
        "detection": {
            "missed_fires": missed,
            "final_error_m": None if missed else 1.0,
            "false_alarms_raised": 0,
            "false_alarms_confirmed": 0,
            "false_alarms_pending": 0,
        },
        "consistency": {"nees_mean": None if missed else 2.0},
        "expectations": {"met": not missed, "failures": []},
    }
