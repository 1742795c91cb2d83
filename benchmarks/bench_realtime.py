"""Realtime mode (1 kHz wall clock) with a controller answering and the recorder on, 10 s:
period statistics, share late by more than 0.5 ms (target <= 1 %), and share of periods whose
command answered that period's state (target >= 99 %)."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from pkg_mcap.experiment import run_experiment


def main(duration: float = 10.0) -> None:
    for law in ("slotine_li", "fpt_svd"):
        with tempfile.TemporaryDirectory() as tmp:
            result = run_experiment("friction", law, "realtime", duration, Path(tmp) / "run",
                                    log=lambda m: None)
            log = (Path(tmp) / "run" / "logs" / "plant.log").read_text()
        if result.code != 0:
            print(f"{law}: run failed ({result.failed})")
            continue
        summary = re.search(r"done: (.*)", log).group(1)
        late = float(re.search(r"late \d+ \(([\d.]+) %\)", summary).group(1))
        fresh = float(re.search(r"answered in their period ([\d.]+) %", summary).group(1))
        print(f"{law}: {summary}")
        print(f"  late share {late:.2f} % (target <= 1 %: ratio {1 / max(late, 1e-9):.2f}); "
              f"answered in period {fresh:.2f} % (target >= 99 %: ratio {fresh / 99:.3f})")


if __name__ == "__main__":
    main()
