"""Write synthetic_trials.csv and synthetic_truth.csv beside this script.

Tilt, tensile, breakaway and coast-down trials for every surface preset
(``mecanum.surface.SURFACE_PRESETS``), made by the simulator (``mecanum.simulate.simulate``
for every coast-down) from the presets' coefficients, with seeded noise and rounded to the
instruments' resolutions (noise model: ``mecanum.identify.synthetic``). Deterministic.

    python examples/data/make_synthetic.py
"""

from __future__ import annotations

from pathlib import Path

from mecanum.identify.synthetic import synthetic_trials
from mecanum.io import atomic_write_text

SEED = 2024  # our choice (the paper's year)


def main() -> None:
    here = Path(__file__).resolve().parent
    trials, truth = synthetic_trials(seed=SEED, engine="simulate")
    atomic_write_text(
        here / "synthetic_trials.csv", trials.to_csv(index=False, float_format="%.10g")
    )
    truth["source"] = "mecanum.surface.SURFACE_PRESETS (illustrative presets)"
    atomic_write_text(here / "synthetic_truth.csv", truth.to_csv(index=False, float_format="%.12g"))
    print(f"wrote {len(trials)} trials and {len(truth)} true values to {here.name}/")


if __name__ == "__main__":
    main()
