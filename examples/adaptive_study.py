"""Adaptation on the paper's simulated LWR IV+: the study of gtc.paper.adaptation,
run from a script and printed as tables (`gtc reproduce --only adaptation` runs the
same study into the report, with its verdicts):

  (i)   Exp. 3's zero-stiffness hold (K = -H Omega) on the CAD plant: the controller's
        identified model has a gravity error that nothing resists; how far does the
        arm sag without adaptation, with the gradient and the natural law, and with
        a plant equal to the model?
  (ii)  Exp. 1's trajectory with an unknown payload at the flange (K = PAYLOAD_K H):
        RMS errors per trajectory period, the flange body's mass estimate against
        the plant's, and whether the estimates stay physically consistent;
  (iii) Exp. 1's K sweep with adaptation on, against the GTC.

Everything is computed by gtc.paper.adaptation.adaptation(setup) (the gains, the
payload and the runs are that module's); this script only shows its record. Each
realistic run is repeated with the setup's noise seeds: the tables give the mean
over the seeds, the share of non-physical ticks the worst seed's.

    python examples/adaptive_study.py [--quick] [--json out.json] [--figures DIR]
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

from gtc.paper import adaptation as study
from gtc.paper.experiments import paper_setup


def sag_rows(a: study.Adaptation) -> list[dict]:
    """(i): ||q_err|| [rad] at the end of the hold per controller (mean over seeds)."""
    runs = a.sag_results  # the first seed's runs: GTC, gradient, natural, exact model
    rows = [dict(controller="GTC (no adaptation)", success=runs[0].success,
                 final_q_err=float(np.mean(a.sag_unadapted)), nonphysical_ticks=None)]
    for i, law in enumerate(study.LAWS):
        rows.append(dict(controller=study.LABELS[1 + i], success=runs[1 + i].success,
                         final_q_err=float(np.mean(a.sag_adaptive[i])),
                         nonphysical_ticks=float(np.max(a.sag_nonphysical[i]))))
    rows.append(dict(controller="GTC, plant equal to the model", success=runs[3].success,
                     final_q_err=float(np.mean(a.sag_exact)), nonphysical_ticks=None))
    return rows


def payload_rows(a: study.Adaptation) -> dict:
    """(ii): RMS ||q_err|| [rad], ||qd_err|| [rad/s] per period, the payload body's mass
    estimate [kg] over the last period (means over seeds)."""
    rows = []
    for i, label in enumerate(study.LABELS):
        m_hat = None if i == 0 else float(np.mean(a.mass_estimate[i - 1, :, -1]))
        rows.append(dict(controller=label, success=bool(np.all(a.payload_finished[i])),
                         rms_q_err=np.mean(a.payload_rms_q[i], axis=0).tolist(),
                         rms_qd_err=np.mean(a.payload_rms_qd[i], axis=0).tolist(),
                         mass_estimate=m_hat, mass_error=None if m_hat is None else m_hat - a.mass_true,
                         nonphysical_ticks=None if i == 0 else float(np.max(a.payload_nonphysical[i - 1]))))
    return dict(windows=[list(w) for w in a.windows], true_mass=a.mass_true, initial_mass=a.mass_initial,
                payload=a.payload.mass, k=a.payload_k, rows=rows)


def sweep_rows(a: study.Adaptation) -> list[dict]:
    """(iii): RMS ||q_err|| [rad] per K, the GTC's and each law's (means over seeds)."""
    return [dict(k=k, gtc=float(np.mean(a.gtc_rms_q[i])),
                 **{law: float(np.mean(a.sweep_rms_q[l, i])) for l, law in enumerate(study.LAWS)})
            for i, k in enumerate(a.k_values)]


def _share(x) -> str:
    return "" if x is None else f"{100 * x:.0f} %"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer seeds and periods (the paper setup's quick mode)")
    ap.add_argument("--json", help="also write the numbers to this file")
    ap.add_argument("--figures", help="also draw the study's two figures (PNG) into this folder")
    args = ap.parse_args(argv)
    setup = paper_setup(quick=args.quick)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # K = -H Omega is run on purpose (no certificate)
        a = study.adaptation(setup, progress=lambda text: print(f"# {text}", flush=True))

    sag = sag_rows(a)
    print(f"\n(i) zero-stiffness hold (K = -H Omega), CAD plant (gravity {100 * a.gravity_mismatch:.1f} % off the "
          f"model): ||q_err|| at the end [rad]")
    print("| controller | final | ticks with a non-physical estimate |\n|---|---|---|")
    for row in sag:
        print(f"| {row['controller']} | {row['final_q_err']:.4f} | {_share(row['nonphysical_ticks'])} |")

    pay = payload_rows(a)
    heads = ", ".join(f"{t0:g}-{t1:g}" for t0, t1 in pay["windows"])
    print(f"\n(ii) Exp. 1's trajectory, unknown {pay['payload']:g} kg payload, K = {pay['k']:g} H; the plant's payload "
          f"body: {pay['true_mass']:.3f} kg, the estimate's start {pay['initial_mass']:.3f} kg")
    print(f"| controller | RMS ||q_err|| [mrad] over {heads} s | RMS ||qd_err|| [mrad/s] | mass estimate [kg] (error) "
          "| ticks with a non-physical estimate |\n|---|---|---|---|---|")
    for row in pay["rows"]:
        q = ", ".join(f"{1e3 * v:.2f}" for v in row["rms_q_err"])
        qd = ", ".join(f"{1e3 * v:.1f}" for v in row["rms_qd_err"])
        m = "" if row["mass_estimate"] is None else f"{row['mass_estimate']:.3f} ({row['mass_error']:+.3f})"
        print(f"| {row['controller']}{'' if row['success'] else ' (stopped)'} | {q} | {qd} | {m} | "
              f"{_share(row['nonphysical_ticks'])} |")

    sweep = sweep_rows(a)
    print("\n(iii) Exp. 1's K sweep: RMS ||q_err|| [mrad]\n| K | GTC | " + " | ".join(study.LAWS) + " |\n|---|---|"
          + "---|" * len(study.LAWS))
    for row in sweep:
        print(f"| {row['k']:g} H | {1e3 * row['gtc']:.3f} | " + " | ".join(f"{1e3 * row[law]:.3f}" for law in study.LAWS) + " |")

    if args.figures:
        out = Path(args.figures)
        out.mkdir(parents=True, exist_ok=True)
        names = study.fig_pi_hat(a, out) + study.fig_errors(a, out)
        print(f"\nfigures: {', '.join(str(out / n) for n in names)}")
    if args.json:
        Path(args.json).write_text(json.dumps({"sag": sag, "payload": pay, "sweep": sweep, "elapsed": a.elapsed}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
