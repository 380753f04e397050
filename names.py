"""Names that several modules share: the methods, the cases, the paper's numbers and the
authors' per-case settings.

The bottom of the import graph: every other module may import this one, it imports none.
"""
METRIC_NAMES = {"fs": "FS", "ca": "CA", "n": "IW-IES-N", "qu": "IW-IES-Qu", "mix": "IW-IES-Mix"}
BASELINE_NAMES = {"robust": "Robust", "so-cma": "SO-CMA", "hist": "Hist", "es-maml": "ES-MAML"}
METRICS = tuple(METRIC_NAMES)          # the IW-IES variants of Table IV (FS and CA included)
BASELINES = tuple(BASELINE_NAMES)      # the four baselines of Tables II, III, VI, VII
METHOD_NAMES = {**BASELINE_NAMES, **METRIC_NAMES}

ROBOT_NAMES = {"swimmer": "Swimmer", "hopper": "Hopper", "halfcheetah": "HalfCheetah"}
ROBOTS = tuple(ROBOT_NAMES)

PAPER = {  # the paper's average return over the adaptation generations: Tables II, IV, VI, VII
    "1": dict(fs=-49.12, ca=-37.94, n=-23.53, qu=-9.34, mix=-8.65,
              robust=-16.99, **{"so-cma": -25.99, "hist": -17.22, "es-maml": -15.69}),
    "2": dict(fs=-79.53, ca=-78.48, n=-38.59, qu=-78.50, mix=-31.43,
              robust=-79.59, **{"so-cma": -79.79, "hist": -79.55, "es-maml": -79.90}),
    "3": dict(fs=-42.91, ca=-39.67, n=-29.97, qu=-9.70, mix=-8.85,
              robust=-21.42, **{"so-cma": -17.71, "hist": -31.65, "es-maml": -23.46}),
    "swimmer": dict(fs=-17.48, ca=15.41, n=17.63, qu=21.14, mix=21.78,
                    robust=8.22, **{"so-cma": 8.55, "hist": 12.75, "es-maml": 6.62}),
    "hopper": dict(fs=-8.64, ca=48.35, n=53.19, qu=68.81, mix=70.95,
                   robust=40.74, **{"so-cma": 36.64, "hist": 48.89, "es-maml": 46.57}),
    "halfcheetah": dict(fs=-70.12, ca=3.57, n=15.31, qu=29.19, mix=32.48,
                        robust=6.56, **{"so-cma": -9.49, "hist": -10.63, "es-maml": -4.13}),
    # Table III: Case I with discrepancy (IW-IES is its -Mix)
    "1-disc": dict(mix=-11.57, robust=-42.38, **{"so-cma": -51.67, "hist": -38.05, "es-maml": -53.49})}


# The authors' per-case settings (docs/paper-notes.md), what run.py uses where a flag is not given.  rho = 1 / tau of their scripts; decay_* is
# the fraction of the adaptation generations over which 1/rho falls to 0.
# goal_velocities: how the robots' v_g is drawn (envs_mujoco.Locomotion); the authors' task
# files are what Table VII comes from.  Navigation has no v_g: its results record "uniform".
# train_velocities: the range U(LO, HI) of v_g the robots' baselines pre-train their universal
# policy over.  Hopper's is U(0.5, 1.0), chosen by the like-for-like study (docs/report.md):
# over it, pre-trained at lr 1e-2, each of Hopper's four baseline cells lands within 1.6-7.5
# of the paper's at 10 x 3, where U(0.3, 0.7) left them 23-38 below.
CASE_DEFAULTS = {
    "1": dict(pretrain_generations=200, pretrain_lr=1e-2, generations=200, lr=1e-3,
              rho_n=1 / 10, decay_n=1 / 3, rho_q=1 / 0.5, decay_q=1.0,
              goal_velocities="uniform"),
    "2": dict(pretrain_generations=500, pretrain_lr=5e-3, generations=1000, lr=5e-3,
              rho_n=1 / 100, decay_n=1 / 3, rho_q=1 / 0.05, decay_q=1.0,
              goal_velocities="uniform"),
    "3": dict(pretrain_generations=500, pretrain_lr=1e-3, generations=500, lr=1e-3,
              rho_n=1 / 10, decay_n=1 / 3, rho_q=1 / 0.5, decay_q=1.0,
              goal_velocities="uniform"),
    "swimmer": dict(pretrain_generations=500, pretrain_lr=1e-2, generations=200, lr=1e-3,
                    rho_n=1 / 5, decay_n=1 / 5, rho_q=1 / 0.5, decay_q=1.0,
                    goal_velocities="paper", train_velocities="0.0,0.5"),
    "hopper": dict(pretrain_generations=500, pretrain_lr=1e-2, generations=200, lr=1e-3,
                   rho_n=1 / 20, decay_n=1 / 4, rho_q=1 / 0.5, decay_q=1.0,
                   goal_velocities="paper", train_velocities="0.5,1.0"),
    "halfcheetah": dict(pretrain_generations=500, pretrain_lr=1e-2, generations=200, lr=1e-3,
                        rho_n=1 / 3, decay_n=1 / 4, rho_q=1 / 0.1, decay_q=1.0,
                        goal_velocities="paper", train_velocities="0.3,0.7"),
}

# What a robot baseline's file (or cached universal policy) without a train_velocities of its
# own was pre-trained over: every baseline's range before the setting existed (and Hopper's
# default before the like-for-like study).
TRAIN_VELOCITIES_BEFORE = {"swimmer": "0.0,0.5", "hopper": "0.3,0.7", "halfcheetah": "0.3,0.7"}


def velocity_range(text):
    """'LO,HI' (a --train-velocities range U(LO, HI)) as the floats (LO, HI); ValueError when
    it is not two numbers."""
    lo, hi = (float(v) for v in text.split(","))
    return lo, hi


def velocity_text(text):
    """A range 'LO,HI' as results files spell it: '0,1' -> '0.0,1.0' (ValueError as above)."""
    return "{},{}".format(*velocity_range(text))


def case_name(case):
    """'Case 1', 'Hopper', ...; '1-disc' (a results file's Table III column) is 'Case 1, discrepancy'."""
    if case.endswith("-disc"):
        return case_name(case[:-5]) + ", discrepancy"
    return ROBOT_NAMES[case] if case in ROBOTS else f"Case {case}"
