"""A stand-in for one sweep run (no rendering): fails once for seed 1, always for seed 3."""

import os
from pathlib import Path


def fake_run(path, quick, seed, overrides):
    loss = overrides.get("network.loss", 0.0)
    if seed == 3:
        raise RuntimeError(f"seed {seed} always fails")
    marker = Path(f"{os.environ['FIREBENCH_FAKE_MARKER']}.{loss}")
    if seed == 1 and not marker.exists():
        marker.write_text("failed once")
        raise RuntimeError("transient failure")
    return {
        "alarms_raised": 1,
        "detection": {"final_error_m": loss + seed},
        "expectations": {"met": True},
    }
