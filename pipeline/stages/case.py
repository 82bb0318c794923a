"""Command ``case``: one deterministic opening in engineering units (not a DVC stage)."""

from __future__ import annotations

import argparse


HELP = "one deterministic opening in engineering units: peak force [N], g, inflation time [s], C_x, fill constant"
DESCRIPTION = HELP + """

The case goes through the sample stage's conversion to the model's groups and the
simulate stage's evaluation (the Monte Carlo's mode by default: continued), and prints the
peak force [N], the payload's load factor [g], the inflation time [s], the opening-load
factor C_x = F / (q0 C_D0 S_0), the fill constant n = t_i V0 / D0, the steady drag
C_D q0 S_p [N] and the history as a table. It is one opening at one set of
coefficients: the model's own load, without the model form's scatter, which the Monte
Carlo's design load carries (dvc repro).

Coefficients: --evidence (the compare stage's metrics/model_form.json: the type's central
reconstructed C_R / C_D and the coefficients the reconstruction held) or explicitly
(--c-r-over-c-d, with --b-x, --b-r, --r0, --c-d-factor, --rp-over-d0,
--canopy-mass-fraction or the paper's values); explicit ones override the evidence's.
With neither, refused in one line.

Example:
  python -m pipeline case --type ringsail --d0-m 10 --parachute-mass-kg 12
      --payload-mass-kg 600 --altitude-m 3000 --velocity-m-s 70
      --evidence metrics/model_form.json --plot case.png
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--type", required=True, help="parachute type of the C_D(Mach) table (ringsail, ...)")
    parser.add_argument("--d0-m", type=float, required=True, help="constructed diameter D_0 [m]")
    parser.add_argument("--parachute-mass-kg", type=float, required=True, help="parachute mass [kg]")
    parser.add_argument("--payload-mass-kg", type=float, required=True, help="payload (forebody) mass [kg]")
    parser.add_argument("--altitude-m", type=float, required=True, help="altitude at the start of inflation [m]")
    speed = parser.add_mutually_exclusive_group(required=True)
    speed.add_argument("--velocity-m-s", type=float, help="true airspeed V_0 [m/s]")
    speed.add_argument("--mach", type=float, help="Mach number [-]")
    parser.add_argument("--trajectory-angle-deg", type=float, default=0.0,
                        help="flight-path angle, positive below the horizontal [deg] [0]")
    parser.add_argument("--density-factor", type=float, default=1.0, help="multiplies the US 1976 density [1]")
    parser.add_argument("--line-length-m", type=float, default=None, help="suspension-line length [m] [D_0]")
    parser.add_argument("--evidence", default=None,
                        help="the compare stage's per-type evidence (metrics/model_form.json): central coefficients")
    parser.add_argument("--c-r-over-c-d", type=float, default=None, help="C_R / C_D [-]")
    parser.add_argument("--b-x", type=float, default=None, help="axial apparent-mass coefficient B_x [-]")
    parser.add_argument("--b-r", type=float, default=None, help="radial apparent-mass coefficient B_r [-]")
    parser.add_argument("--r0", type=float, default=None, help="initial r_c = R_c / R_p [-]")
    parser.add_argument("--c-d-factor", type=float, default=None, help="multiplies the type's C_D(Mach) [-]")
    parser.add_argument("--rp-over-d0", type=float, default=None, help="R_p / D_0 [-]")
    parser.add_argument("--canopy-mass-fraction", type=float, default=None, help="m_c / m_p [-]")
    parser.add_argument("--mode", choices=("continued", "paper"), default="continued",
                        help="the model's mode [continued, the Monte Carlo's]")
    parser.add_argument("--history-csv", default=None, help="write the whole history to this CSV file")
    parser.add_argument("--plot", default=None, help="write a figure of the history to this PNG file")


def run(args: argparse.Namespace) -> int:
    # Imported here: the command line loads a command's library only to run it.
    from pipeline.montecarlo.opening_output import case_command

    print(case_command(vars(args)))
    return 0
