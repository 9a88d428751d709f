"""What the paper prints, transcribed as data: vectors, intermediate V-dots, closed loops.

Source: *Steering Control for a Rigid Body with two Torque Actuators using
Adaptive Back Stepping*, J. Appl. Nonlinear Dyn., 2017. Each printed expression
is a function of a namespace ``n`` of SymPy symbols and definitions, so the
checks can substitute the paper's own definitions into it. Nothing here is
computed: these are the claims under test.
"""

from __future__ import annotations

__all__ = ["BRACKETS", "CLOSED_LOOPS", "G2_EQ1", "G2_EQ2", "STATEMENTS", "STEPS"]

#: g2 as printed in eq. (1) and in eq. (2).
G2_EQ1 = (0, 1, 1)
G2_EQ2 = (0, 1, 0)

#: name -> (definition as printed, printed vector as a function of (x, J)).
BRACKETS = {
    "g3": ("[f, g1]", lambda x, J: (0, -J[1] * x[2], -J[2] * x[1])),
    "g4": ("[f, g2]", lambda x, J: (-J[0] * x[2], 0, -J[2] * x[0])),
    "g5": ("[f, g4]", lambda x, J: (0, 0, -J[2])),
}

# Intermediate V-dots. Each: (after equation, V_k, printed V_k-dot, stage). The stage
# says what is chosen at that point: "a1" alpha1 free, "a2" alpha2 free, "rates" the
# update laws free, "Jrates" the same after J~' = -J^' is substituted, "final" all chosen.
STEPS = {
    "known": [
        ("(5)", "V0", lambda n: n.x1 * (n.z1 + n.alpha1), "a1"),
        ("(6)", "V0", lambda n: -n.x1**2 + n.x1 * n.z1, "a2"),
        ("(8)", "V1", lambda n: -n.x1**2 + n.z1 * (n.z2 + n.alpha2 + n.eta + n.z1) + n.z1 * n.tt, "a2"),
        ("(9)", "V1", lambda n: -n.x1**2 - n.z1**2 + n.z1 * n.z2 + n.z1 * n.tt, "rates"),
        ("(10)", "V2", lambda n: -n.x1**2 - n.z1**2
         + n.z2 * (n.J12 * n.x1 * n.x2 + 2 * n.z2 - n.z1 - 2 * n.x1 + n.eta_dot)
         + n.tt * (n.z1 + 2 * n.z2 + n.eta_dot), "rates"),
        ("(11)", "V2", lambda n: -n.x1**2 - n.z1**2 - n.z2**2 - n.tt**2, "final"),
    ],
    "adaptive": [
        ("(14)", "V0", lambda n: n.x1 * (n.z1 + n.alpha1) + n.J23t * n.x1 * n.x2 * n.x3, "a1"),
        ("(15)", "V0", lambda n: -n.x1**2 + n.x1 * n.z1 + n.J23t * n.x1 * n.x2 * n.x3, "a2"),
        ("(17)", "V1", lambda n: -n.x1**2 + n.z1 * (n.z2 + n.alpha2 + n.eta + n.z1)
         + n.J23t * (n.x1 * n.x2 * n.x3 + n.z1 * n.x2 * n.x3) + n.J31t * n.z1 * n.x1 * n.x3
         + n.z1 * n.tt, "a2"),
        ("(18)", "V1", lambda n: -n.x1**2 - n.z1**2 + n.z1 * n.z2
         + n.J23t * (n.x1 * n.x2 * n.x3 + n.z1 * n.x2 * n.x3) + n.J31t * n.z1 * n.x1 * n.x3
         + n.z1 * n.tt, "rates"),
        ("(20)", "V2", lambda n: -n.x1**2 - n.z1**2
         + n.z2 * (n.J12h * n.x1 * n.x2 + 2 * n.z2 - n.z1 - 2 * n.x1 + n.eta_dot)
         + n.tt * (n.z1 + 2 * n.z2 + n.eta_dot)
         + n.J23t * (n.x1 * n.x2 * n.x3 + n.z1 * n.x2 * n.x3 + 2 * n.z2 * n.x2 * n.x3 + n.J23t_dot)
         + n.J31t * (n.z1 * n.x1 * n.x3 + 2 * n.z2 * n.x1 * n.x3 + n.J31t_dot)
         + n.J12t * (n.z2 * n.x1 * n.x2 + n.J12t_dot), "rates"),
        ("(20')", "V2", lambda n: -n.x1**2 - n.z1**2
         + n.z2 * (n.J12h * n.x1 * n.x2 + 2 * n.z2 - n.z1 - 2 * n.x1 + n.eta_dot)
         + n.tt * (n.z1 + 2 * n.z2 + n.eta_dot)
         + n.J23t * (n.x1 * n.x2 * n.x3 + n.z1 * n.x2 * n.x3 + 2 * n.z2 * n.x2 * n.x3 - n.J23h_dot)
         + n.J31t * (n.z1 * n.x1 * n.x3 + 2 * n.z2 * n.x1 * n.x3 - n.J31h_dot)
         + n.J12t * (n.z2 * n.x1 * n.x2 - n.J12h_dot), "rates"),
        ("(21)", "V2", lambda n: -n.x1**2 - n.z1**2 - n.z2**2 - n.tt**2, "final"),
    ],
}

#: The printed closed loops: error variable -> printed rate.
CLOSED_LOOPS = {
    "known": ("(12)", {
        "x1": lambda n: n.z1 - n.x1,
        "z1": lambda n: n.z2 - n.z1 - n.x1 + n.tt,
        "z2": lambda n: -n.z2 - n.z1 + 2 * n.tt,
    }),
    "adaptive": ("(22)", {
        "x1": lambda n: n.z1 - n.x1 + n.J23t * n.x2 * n.x3,
        "z1": lambda n: n.z2 - n.z1 - n.x1 + n.tt + n.J31t * n.x1 * n.x3 + n.J23t * n.x2 * n.x3,
        "z2": lambda n: -n.z2 - n.z1 + n.J12t * n.x1 * n.x2 + 2 * n.tt
        + 2 * n.J31t * n.x1 * n.x3 + 2 * n.J23t * n.x2 * n.x3,
    }),
}

#: id -> (equation, statement as printed or closely paraphrased).
STATEMENTS = {
    "eq1-g2": ("(1)-(2)", "Eq. (1) prints g2 = (0, 1, 1); eq. (2) defines g2 = (0, 1, 0)."),
    "P1": ("(2)", "(P1) The vector fields g1(x) and g2(x) are linearly independent."),
    "bracket-g3": ("(2)", "g3 = [f, g1](x) = (0, -J31 x3, -J12 x2)."),
    "bracket-g4": ("(2)", "g4 = [f, g2](x) = (-J23 x3, 0, -J12 x1)."),
    "bracket-g5": ("(2)", "g5 = [f, g4](x) = (0, 0, -J12)."),
    "P2": ("(2)", "(P2) System (2) satisfies the LARC at each x in R^3: span{g1, g2, g5}(x) = R^3 for all x."),
    "setpoint-wlog": ("SP", "Without loss of generality x_des = 0, by a suitable translation of the coordinates."),
    "known-vdot-steps": ("(5)-(11)", "The intermediate V-dots of the known-parameter derivation."),
    "known-vdot": ("(11)", "V2-dot = -x1^2 - z1^2 - z2^2 - theta_tilde^2."),
    "known-closed-loop": ("(12)", "x1' = z1 - x1, z1' = z2 - z1 - x1 + theta_tilde, z2' = -z2 - z1 + 2 theta_tilde."),
    "known-convergence": ("(12)", "x1, z1, z2 -> 0 and theta_hat -> theta_ss, so x2 -> 0 and x3 -> 0."),
    "known-bounded": ("(12)", "Section 5: the controller guarantees that the closed loop (12) remains bounded."),
    "adaptive-vdot-steps": ("(14)-(21)", "The intermediate V-dots of the unknown-parameter derivation."),
    "adaptive-vdot": ("(21)", "V2-dot = -x1^2 - z1^2 - z2^2 - theta_tilde^2."),
    "adaptive-closed-loop": ("(22)", "The closed loop (22) in x1, z1, z2 with the parameter errors J~."),
    "adaptive-convergence": ("(22)", "x1, z1, z2 -> 0 and theta_hat -> theta_ss, so x2 -> 0 and x3 -> 0."),
    "adaptive-bounded": ("(22)", "Section 5: the controller guarantees that the closed loop (22) remains bounded."),
}
