"""Section 5, the paper's findings: each qualitative claim checked for both formulations."""


def write(doc, plan, results):
    """Section 5 from ``results.findings``."""
    df = results.findings
    doc.heading("5. The paper's findings")
    run = df.attrs["run"]
    holds = df.groupby("formulation")["holds"].agg(["sum", "count"])
    doc.text(f"Each qualitative claim of the paper's section 4.2 and conclusions, checked (never forced) for both "
             f"formulations and both starts (modal, {run['n_modes']} modes, dt = {run['dt']:g} s, "
             f"{run['integrator']}); `values` are the compared quantities in the claimed order (m). "
             + "; ".join(f"{f}: {int(r['sum'])} of {int(r['count'])} hold" for f, r in holds.iterrows()) + ".")
    doc.table("findings", df, ["finding", "formulation", "start", "holds", "values"])
