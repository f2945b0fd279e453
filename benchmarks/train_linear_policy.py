"""Train a linear policy (on the observation or on fixed features) with Augmented Random Search, through the Gymnasium env.

ARS V1-t (Mania, Guy and Recht 2018, "Simple random search provides a competitive approach
to reinforcement learning", Algorithm 1 with the top-b directions): per iteration draw N
directions ``delta_k`` (Gaussian, the policy's shape), roll out ``W +- nu delta_k``, keep the
b directions with the best ``max(r+, r-)``, and step

    W <- W + alpha / (b sigma_R) * sum_k (r+_k - r-_k) delta_k       (sigma_R: std of the 2b returns)

The policy ``W`` itself is rolled out too each iteration and the best one so far is returned
(the step can land on a worse policy when ``nu`` is large).

The policy is ``a = clip(W obs + c, -1, 1)`` on the environment's observation (QUBE:
``[cos theta, sin theta, cos alpha, sin alpha, dtheta, dalpha]``), volts = a x 10 V. With
``--odd`` (the default) the plant's symmetry ``x -> -x, u -> -u`` is built in: the even
entries (the cosines) and the bias ``c`` keep weight 0, so the search has 4 dimensions on the
QUBE and the policy cannot push the arm off-centre.

``--features swingup`` makes it ``a = clip(W phi(obs), -1, 1)`` on the fixed features
:data:`SWINGUP_FEATURES` (:class:`furuta_controllers.learned.ProductFeatures`): a balance block
``gate * [sin theta, sin alpha, dtheta, dalpha]`` switched on near upright, and a swing-up block
``(1 - gate) * [energy dalpha cos alpha, sin theta, dtheta, 1]`` (Astrom and Furuta's energy
pump, arm centring, and one even term that starts the swing from rest hanging, where every odd
feature is 0). The features are structure; ARS learns the 8 weights, from zero. No bias.
Each weight's exploration is scaled (:data:`SWINGUP_SCALES`).

``--train-set KEY=VALUE`` changes the training episodes only. The swing-up policy is trained
with the arm trip moved out of the way (``--train-set arm_trip=1000``): with the QUBE's
+-2 rad trip on, almost every perturbation of a policy that moves the pendulum ends the
episode within 0.1-1 s, so the search falls back to "hold still, hanging" (return ~120 of
600) and stays there (tried: from zero, with wider exploration, and with the balance block
started from ``ars_balance``, 30-60 iterations each). Without the trip the return rises
smoothly; the reward's ``0.2 |theta| / pi`` term keeps the arm near the centre, and the
result is scored with the trip on.

All rollouts of an iteration use the same episode seed (common random numbers), so the run is
deterministic for a given ``--seed`` whatever ``--workers`` is; workers are ``spawn``ed with
one BLAS thread (as the sweeps' process pool). Needs only numpy and gymnasium. The result is
scored by the benchmark runner on the full scenario (as ``furuta-bench run --controller
learned --set ctrl.policy=OUT`` would) beside LQR (balance) or swingup_lqr (swing-up).

Run (each about 2-3 minutes on two shared cores):

    python benchmarks/train_linear_policy.py --out /tmp/ars_balance.json
    python benchmarks/train_linear_policy.py --scenario qube/balance-v1 --iterations 40 --workers 2 --out /tmp/p.npz
    python benchmarks/train_linear_policy.py --scenario qube/swingup-v1 --features swingup --train-set arm_trip=1000 \
        --iterations 40 --duration 6 --noise 0.2 --workers 2 --out /tmp/ars_swingup.json
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import multiprocessing
import os
import shlex
import sys
import time

# One BLAS thread here and in the spawned workers (furuta_bench.execution.sweeps.executors.BLAS_ENV).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

from furuta_bench.execution.registry import load_controller
from furuta_bench.gym import FurutaBenchEnv
from furuta_bench.sim.metrics import episode_metrics
from furuta_bench.sim.runner import run
from furuta_bench.sim.scenarios import Scenario
from furuta_controllers.learned import Policy, ProductFeatures, policy_factory, save_policy

SWINGUP_FEATURES = (
    ("gate", "sin(theta)"),
    ("gate", "sin(alpha)"),
    ("gate", "dtheta"),
    ("gate", "dalpha"),
    ("1-gate", "energy", "dalpha", "cos(alpha)"),
    ("1-gate", "sin(theta)"),
    ("1-gate", "dtheta"),
    ("1-gate",),
)
"""``--features swingup`` (module docstring); the gate is ``((1 + cos alpha) / 2)^GATE_POWER``."""
SWINGUP_SCALES = (1.0, 3.0, 0.3, 0.3, 5.0, 1.0, 0.3, 0.03)
"""Exploration scale of each swing-up feature's weight (ARS's ``delta`` is multiplied by it): about
the weight that gives a full action at the feature's typical size, and small on the constant,
whose every push trips the arm."""
GATE_POWER = 40.0
"""0.93 at 5 deg from upright, 0.06 at 30 deg: the catch region (ProductFeatures)."""
FEATURE_SETS = ("none", "swingup")
BASELINES = {"none": "lqr", "swingup": "swingup_lqr"}


def make_features(kind: str, scenario: Scenario) -> ProductFeatures | None:
    """The fixed feature map ``kind`` for ``scenario`` (its energy coefficient from the prior)."""
    if kind == "none":
        return None
    prior = scenario.prior_params()
    coefficient = prior.Jp_pivot / (2.0 * prior.mp * prior.g * prior.lp)  # (Jp + mp lp^2) / (2 mp g lp), s^2
    return ProductFeatures(SWINGUP_FEATURES, angle="alpha", energy_coefficient=coefficient, gate_power=GATE_POWER)


def make_policy(params: np.ndarray, env: FurutaBenchEnv, features: ProductFeatures | None, info=None) -> Policy:
    """The Policy of parameters ``[W | c]`` (n_inputs x (n_inputs_of_W + 1)) in ``env``'s observation."""
    layout = env.layout
    return Policy((params[:, :-1],), (params[:, -1],), env.scenario.plant, layout.measurement_labels, layout.labels, info or {}, features)


_WORKER: tuple[FurutaBenchEnv, ProductFeatures | None] | None = None


def _worker_env(scenario: str, duration: float | None, kind: str = "none", settings: dict | None = None) -> None:
    global _WORKER
    overrides = {**(settings or {}), **({"duration": duration} if duration else {})}
    env = FurutaBenchEnv(scenario, overrides=overrides or None)
    _WORKER = (env, make_features(kind, env.scenario))


def rollout(args: tuple[np.ndarray, int]) -> float:
    """Return of one episode of the policy of ``params`` (rows: [W | c]) from ``seed``."""
    params, seed = args
    env, features = _WORKER
    act = make_policy(params, env, features).act
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total += reward
        if terminated or truncated:
            return total


def train(
    scenario: str,
    *,
    iterations: int,
    directions: int,
    top: int,
    step: float,
    noise: float,
    seed: int,
    duration: float | None,
    workers: int,
    odd: bool = True,
    features: str = "none",
    settings: dict | None = None,
    log=print,
    history: list[float] | None = None,
) -> np.ndarray:
    """ARS V1-t from zero; returns the parameters ``[W | c]`` (n_inputs x (n_features + 1)).

    ``settings`` (``--set`` keys) change the training episodes only, e.g. ``{"arm_trip": 1000}``.
    ``history``, if given, receives the return of each iteration's own policy (the learning curve).
    """
    probe = FurutaBenchEnv(scenario)
    feature_map = make_features(features, probe.scenario)
    width = probe.observation_space.shape[0] if feature_map is None else feature_map.size
    params = np.zeros((probe.action_space.shape[0], width + 1))
    mask = np.ones_like(params)
    if feature_map is not None:
        mask[:, :-1] = SWINGUP_SCALES
        mask[:, -1] = 0.0  # the features carry their own (gated) constant
    elif odd:
        mask[:, [i for i, label in enumerate(probe.layout.labels) if label.startswith("cos(")] + [-1]] = 0.0
    rng = np.random.default_rng(seed)
    best_return, best_params = -np.inf, params
    initargs = (scenario, duration, features, settings)
    pool = None
    if workers > 1:
        spawn = multiprocessing.get_context("spawn")
        pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=spawn, initializer=_worker_env, initargs=initargs)
    else:
        _worker_env(*initargs)
    evaluate = pool.map if pool is not None else map
    try:
        for iteration in range(iterations):
            deltas = rng.standard_normal((directions, *params.shape)) * mask
            episode_seed = seed * 100_003 + iteration
            jobs = [(params + sign * noise * d, episode_seed) for d in deltas for sign in (1.0, -1.0)] + [(params, episode_seed)]
            *perturbed, central = evaluate(rollout, jobs)
            if history is not None:
                history.append(float(central))
            if central > best_return:  # keep the best policy actually rolled out, not the last step's
                best_return, best_params = central, params
            returns = np.array(perturbed).reshape(directions, 2)
            best = np.argsort(-returns.max(axis=1), kind="stable")[:top]
            sigma = returns[best].std() or 1.0
            params = params + step / (top * sigma) * np.tensordot(returns[best, 0] - returns[best, 1], deltas[best], axes=1)
            log(f"iteration {iteration + 1:3d}: policy's return {central:8.2f}, perturbed mean {returns.mean():8.2f}, best {returns.max():8.2f}")
    finally:
        if pool is not None:
            pool.shutdown()
    return best_params


def _settings(pairs: list[str]) -> dict[str, object]:
    settings: dict[str, object] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--train-set {pair}: expected KEY=VALUE")
        try:
            settings[key] = float(value)
        except ValueError:
            settings[key] = value
    return settings


def argument_parser() -> argparse.ArgumentParser:
    """The command line of this script (also parses a policy file's recorded ``info["command"]``, :func:`retrain`)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="qube/balance-v1")
    parser.add_argument("--iterations", type=int, default=40)
    parser.add_argument("--directions", type=int, default=8, help="N, directions per iteration")
    parser.add_argument("--top", type=int, default=4, help="b, best directions used per update")
    parser.add_argument("--step", type=float, default=0.15, help="alpha, step size")
    parser.add_argument("--noise", type=float, default=0.1, help="nu, exploration noise")
    parser.add_argument("--duration", type=float, default=5.0, help="training episode length, s (the score uses the scenario's)")
    parser.add_argument(
        "--train-set", action="append", default=[], metavar="KEY=VALUE", help="a --set setting of the training episodes only (repeatable)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--odd", action=argparse.BooleanOptionalAction, default=True, help="odd policy: no weight on the cosines, no bias")
    parser.add_argument("--features", choices=FEATURE_SETS, default="none", help="fixed features under the linear policy (module docstring)")
    parser.add_argument("--out", required=True, help="policy file to write (.json or .npz)")
    return parser


def train_from_arguments(args: argparse.Namespace, **extra) -> np.ndarray:
    """:func:`train` with the parsed command line ``args`` (``extra``: ``log``, ``history``)."""
    return train(
        args.scenario,
        iterations=args.iterations,
        directions=args.directions,
        top=args.top,
        step=args.step,
        noise=args.noise,
        seed=args.seed,
        duration=args.duration,
        workers=args.workers,
        odd=args.odd,
        features=args.features,
        settings=_settings(args.train_set),
        **extra,
    )


def retrain(command: str, workers: int | None = None) -> dict:
    """Reruns a recorded training ``command`` (a policy file's ``info["command"]``) without writing the policy file.

    So the docs can show the learning curve and check that the committed weights are what the command makes.
    ``workers`` replaces the command's ``--workers`` (the result must not depend on it). Returns the parsed
    settings, the weights ``[W | c]``, each iteration's return and the wall time of the training (s).
    """
    args = argument_parser().parse_args(shlex.split(command)[2:])  # after "python benchmarks/train_linear_policy.py"
    if workers is not None:
        args.workers = workers
    history: list[float] = []
    started = time.perf_counter()
    params = train_from_arguments(args, log=lambda line: None, history=history)
    return {
        "settings": {key: value for key, value in vars(args).items() if key != "out"},
        "params": params.tolist(),
        "returns": history,
        "train_seconds": time.perf_counter() - started,
    }


def main(argv=None) -> int:
    args = argument_parser().parse_args(argv)
    started = time.perf_counter()
    params = train_from_arguments(args)
    elapsed = time.perf_counter() - started
    env = FurutaBenchEnv(args.scenario)
    scenario = env.scenario
    command = "python benchmarks/train_linear_policy.py " + " ".join(sys.argv[1:] if argv is None else argv)
    info = {
        "algorithm": "ARS V1-t (Mania et al. 2018)",
        "command": command,
        "seed": args.seed,
        "scenario": scenario.id,
        "train_seconds": round(elapsed, 1),
    }
    feature_map = make_features(args.features, scenario)
    if feature_map is not None:
        info["learned"] = "the weights on the features (from zero); the features, gate and energy coefficient are fixed structure"
    policy = make_policy(params, env, feature_map, info)
    scores = {}
    baseline = BASELINES[args.features]
    for name, factory in (("learned", policy_factory(policy)), (baseline, load_controller(baseline)), ("zero", load_controller("zero"))):
        metrics = episode_metrics(run(scenario, factory, 0, controller_name=name), scenario)
        scores[name] = {key: metrics[key] for key in ("status", "success", "rms_balanced", "rms_tracked_error", "control_effort_V2s")}
    policy = make_policy(params, env, feature_map, {**info, "scores_seed0": scores})
    save_policy(args.out, policy)
    print(json.dumps({"out": args.out, "train_seconds": round(elapsed, 1), "scores": scores}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
