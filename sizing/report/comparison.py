"""Power-to-weight comparison: computed designs beside the published actuators of the catalog.

The published figures come from ``catalogs/actuators.csv`` (each with its
source and basis) and are *only* drawn beside the computed ones: a computed
figure never reads from that table. In the bar chart computed bars are solid,
published ones hatched; in the table they sit in separate columns.
"""

from __future__ import annotations

import numpy as np

from sizing.report import figures
from sizing.report.document import fmt


def published_power_to_weight(path=None):
    """Published actuators with a power-to-weight figure: list of dicts (name, W_per_kg, basis, source)."""
    from sizing import catalog
    df = catalog.load_actuators(path)
    rows = []
    for _, r in df.iterrows():
        v = float(r["peak_power_per_mass"])
        if np.isfinite(v):
            rows.append({"name": str(r["name"]), "W_per_kg": v, "basis": str(r["peak_power_per_mass_basis"]),
                         "source": str(r["source"])})
    return rows


def add_power_to_weight(doc, computed, level=2, title="Power-to-weight against published actuators"):
    """Add the bar chart and the table.

    Parameters
    ----------
    computed : sequence of (label, W_per_kg, basis)
        The tool's candidates (basis: how the peak power was obtained).
    """
    published = published_power_to_weight()
    doc.heading(title, level)
    doc.figure(figures.power_to_weight_figure([(c[0], c[1]) for c in computed if np.isfinite(c[1])],
                                              [(p["name"], p["W_per_kg"]) for p in published]),
               "power-to-weight", "Peak output power per actuator mass: computed designs (solid) and published "
                                  "figures (hatched, sources in the table below).")
    rows = [(c[0], fmt(c[1]), "", c[2], "this tool (models)") for c in computed]
    rows += [(p["name"], "", fmt(p["W_per_kg"]), p["basis"], p["source"]) for p in published]
    doc.table(["system", "computed [W/kg]", "published [W/kg]", "basis", "source"], rows,
              caption="Power-to-weight: computed and published values, kept apart",
              kinds=("", "computed", "published", "", ""),
              notes="Published values from catalogs/actuators.csv, shown for comparison only.")
    return doc
