"""Plain-words explanations of the paper's verdicts, printed under each claim in the Markdown report.

A design's own claims carry their explanation in the claim registry (`design.ledger.CLAIMS`).

These explain what the checks compute; they decide nothing. The tests pin the
verdicts they explain (tests/test_ledger.py), so a changed verdict fails a test
before this text can go stale unnoticed.
"""

__all__ = ["EXPLANATIONS"]

EXPLANATIONS = {
    "eq1-g2": "Eq. (1) puts the second torque on axes 2 and 3; eqs. (2)-(3) and the physics put it on "
              "axis 2 only. The two cannot both hold; everything downstream uses eq. (2).",
    "P1": "e1 and e2 are constant and independent.",
    "bracket-g3": "With [f, g] = (dg/dx) f - (df/dx) g, [f, g1] is minus the first column of df/dx: as printed.",
    "bracket-g4": "Likewise [f, g2] is minus the second column of df/dx: as printed.",
    "bracket-g5": "[f, g4] is (0, J31 (J23 x3^2 + J12 x1^2), 0), not (0, 0, -J12). The printed vector is a "
                  "bracket of depth three of another shape, [g1, g4] = [g2, g3].",
    "P2": "LARC holds for every body with j1 != j2, but through [g1, [f, g2]], not through g5 = [f, g4] as "
          "the paper defines it (that g5 lies along e2, so {g1, g2, g5} never spans). With j1 = j2, x3 is "
          "constant whatever the torques, and LARC fails everywhere.",
    "sussmann-bad-brackets": "Every bad bracket to depth 3 vanishes at the origin, so Sussmann's sufficient "
                             "condition for small-time local controllability is met to that depth.",
    "setpoint-wlog": "x3' = J12 x1 x2 does not contain u, so only points with x1 x2 = 0 can be held, and "
                     "shifting the coordinates adds terms to the drift: x_des = 0 is a real restriction.",
    "known-vdot-steps": "One printed step, before eq. (11), writes theta_hat' where theta_tilde' belongs in the "
                        "theta_tilde(z1 + 2 z2 + ...) term. The update laws chosen next are right for the "
                        "correct expression, so the final V-dot still holds.",
    "known-vdot": "The final V-dot is an exact identity of the closed loop.",
    "known-closed-loop": "Eq. (12) is exactly the closed loop in the error variables.",
    "known-convergence": "V-dot does not involve x3 or eta separately, so the closed loop has a whole line of "
                         "equilibria x1 = x2 = theta_tilde = 0, x3 = -eta. In fact x3 - J12 x1^2/2 never "
                         "changes: x3 ends at x3(0) - J12 x1(0)^2/2 (23/48 rad/s from the paper's start), "
                         "not at 0.",
    "known-bounded": "True, by the classical argument the paper leaves out: V bounds the errors, V-dot puts "
                     "x1, z1, z2, theta_tilde in L2, and x3' = J12 x1 (z1 - x1) is then integrable, so x3 "
                     "settles (on a value other than 0) and eta with it.",
    "adaptive-bounded": "True by the same argument, with the estimates bounded by V through the parameter "
                        "errors.",
    "adaptive-vdot-steps": "The same misprint as in the known case, in both printed forms of the V2-dot "
                           "before eq. (21).",
    "adaptive-vdot": "The final V-dot is an exact identity, but it does not involve the parameter errors.",
    "adaptive-closed-loop": "Eq. (22) is exactly the closed loop in the error variables.",
    "adaptive-convergence": "The same equilibrium line as the known case (with any estimates), so x = 0 is "
                            "not attractive.",
}
