"""The numbers Billing et al. (2016) published, in one place (Section 7, Figures 7 and 10).

Nothing else in the package may write these numbers down: the report and the figures read
them from here.
"""

from __future__ import annotations

from psl_repro.outcomes import Outcome

CITATION = ("Billing, E. A., Svensson, H., Lowe, R. and Ziemke, T. (2016). Finding Your Way from the Bed "
            "to the Kitchen: Reenacting and Recombining Sensorimotor Episodes Learned from Human "
            "Demonstration. Frontiers in Robotics and AI 3:9. doi:10.3389/frobt.2016.00009")

#: Overall goal-reach frequencies, fractions of all runs of a mode (Section 7).
GOAL_RATES: dict[str, dict[Outcome, float]] = {
    "overt": {Outcome.CORRECT: 0.65, Outcome.WRONG_GOAL: 0.29, Outcome.FAILED: 0.06},
    "covert": {Outcome.CORRECT: 0.75, Outcome.WRONG_GOAL: 0.07, Outcome.FAILED: 0.18},
}

#: Two-tailed t-test of overt against covert execution times, all runs (Section 7.1).
TIME_TEST_P_BELOW = 0.005

#: Storage-room prediction errors against the rest of the path (Section 7.1, Figure 10).
STORAGE_DELTA_P = {"covert": ("<", 0.005), "overt": ("=", 0.14)}

#: Section 7.1: the δ of overt against covert runs over their storage-room periods
#: (0 < t < 4 s overt, 0 < t < 7.5 s covert), two-tailed t-test: no significant difference.
DELTA_WINDOWS_S = {"overt": 4.0, "covert": 7.5}
DELTA_WINDOWS_P = 0.24

#: Section 7.1, Figure 10 (storage → TV, a typical run of each mode): time of exit from the
#: storage room and total execution time, seconds.
STORAGE_EXIT_S = {"overt": 4.0, "covert": 17.5}
STORAGE_TOTAL_S = {"overt": 18.0, "covert": 30.0}

#: Section 7.1, Figure 11 (bed → elevator): total time of a typical run of each mode, seconds;
#: the covert run loses a segment after its first 15 s, which resemble the overt run's.
ELEVATOR_TOTAL_S = {"overt": 29.0, "covert": 18.0}
ELEVATOR_SIMILAR_FIRST_S = 15.0

#: Section 7.1: the conditions with the strongest overt/covert time difference, and the sign
#: of covert minus overt there (+1 covert longer, -1 covert shorter).
STRONGEST_TIME_DIFFERENCES = {"storage-tv": +1, "bed-elevator": -1}

#: Section 8: runs reaching any goal (correct or another), fractions of all runs of a mode.
ANY_GOAL = {"overt": 0.94, "covert": 0.82}

#: Section 8: "the robot's ability to pursue the correct goal is significantly better during
#: covert action" (75 % against 65 %, Section 7); the paper names no test.
COVERT_BETTER_CORRECT = True

#: Runs per condition and mode, conditions, and training epochs of the paper's experiment.
REPETITIONS = 20
N_CONDITIONS = 9
EPOCHS = 8

#: The paper's hypotheses (Section 6), in our words.
HYPOTHESES = {
    "H1": ("Section 6, H1: the system can reenact all nine conditions of Section 5 covertly, each internal "
           "simulation connecting the sensory-motor state perceived at the start with the one that belongs "
           "to the goal."),
    "H2": ("Section 6, H2: since the simulation runs at the robot's own 20 Hz, an internal simulation should "
           "take about as long as the corresponding overt behaviour."),
}

#: What the paper found for each hypothesis (Section 7).
FINDINGS = {
    "H1": (f"the goal of each of the {REPETITIONS * N_CONDITIONS} covert runs was identified by eye from plots of "
           f"its simulated sensory-motor patterns; {GOAL_RATES['covert'][Outcome.CORRECT]:.0%} reached the correct goal "
           f"(per condition: Figure 7)"),
    "H2": (f"a two-tailed t-test over all runs separates overt and covert times (p < {TIME_TEST_P_BELOW}), so the "
           f"data contradict H2; simulations were longer in storage → TV and shorter in the bottom three "
           f"conditions of Figure 9 (Section 7.1)"),
}


#: The paper's own conclusion on each hypothesis (Section 8).
CONCLUSIONS = {"H1": "supported", "H2": "not confirmed"}


def rate_text(mode: str) -> str:
    r = GOAL_RATES[mode]
    return " / ".join(f"{r[o]:.0%} {o.label}" for o in (Outcome.CORRECT, Outcome.WRONG_GOAL, Outcome.FAILED))
