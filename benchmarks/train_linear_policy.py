"""Train a linear policy for a scenario with Augmented Random Search, through the Gymnasium env.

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
QUBE and the policy cannot push the arm off-centre. All
rollouts of an iteration use the same episode seed (common random numbers), so the run is
deterministic for a given ``--seed`` whatever ``--workers`` is. Needs only numpy and
gymnasium. The result is scored by the benchmark runner on the full scenario (as
``furuta-bench run --controller learned --set ctrl.policy=OUT`` would) beside LQR.

Run (about 2 minutes on one free core):

    python benchmarks/train_linear_policy.py --out /tmp/ars_balance.json
    python benchmarks/train_linear_policy.py --scenario qube/balance-v1 --iterations 40 --workers 2 --out /tmp/p.npz
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
from furuta_controllers.learned import Policy, policy_factory, save_policy

from furuta_bench.gym import FurutaBenchEnv
from furuta_bench.metrics import episode_metrics
from furuta_bench.registry import load_controller
from furuta_bench.runner import run

_ENV: FurutaBenchEnv | None = None


def _worker_env(scenario: str, duration: float | None) -> None:
    global _ENV
    _ENV = FurutaBenchEnv(scenario, overrides={"duration": duration} if duration else None)


def rollout(args: tuple[np.ndarray, int]) -> float:
    """Return of one episode of the linear policy ``params`` (rows: [W | c]) from ``seed``."""
    params, seed = args
    env = _ENV
    weights, bias = params[:, :-1], params[:, -1]
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        action = np.clip(weights @ obs + bias, -1.0, 1.0).astype(np.float32)
        obs, reward, terminated, truncated, _ = env.step(action)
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
    log=print,
) -> np.ndarray:
    """ARS V1-t; returns the parameters ``[W | c]`` (n_inputs x (n_obs + 1))."""
    probe = FurutaBenchEnv(scenario)
    params = np.zeros((probe.action_space.shape[0], probe.observation_space.shape[0] + 1))
    mask = np.ones_like(params)
    if odd:
        mask[:, [i for i, label in enumerate(probe.layout.labels) if label.startswith("cos(")] + [-1]] = 0.0
    rng = np.random.default_rng(seed)
    best_return, best_params = -np.inf, params
    pool = concurrent.futures.ProcessPoolExecutor(workers, initializer=_worker_env, initargs=(scenario, duration)) if workers > 1 else None
    if pool is None:
        _worker_env(scenario, duration)
    evaluate = pool.map if pool is not None else map
    try:
        for iteration in range(iterations):
            deltas = rng.standard_normal((directions, *params.shape)) * mask
            episode_seed = seed * 100_003 + iteration
            jobs = [(params + sign * noise * d, episode_seed) for d in deltas for sign in (1.0, -1.0)] + [(params, episode_seed)]
            *perturbed, central = evaluate(rollout, jobs)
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="qube/balance-v1")
    parser.add_argument("--iterations", type=int, default=40)
    parser.add_argument("--directions", type=int, default=8, help="N, directions per iteration")
    parser.add_argument("--top", type=int, default=4, help="b, best directions used per update")
    parser.add_argument("--step", type=float, default=0.15, help="alpha, step size")
    parser.add_argument("--noise", type=float, default=0.1, help="nu, exploration noise")
    parser.add_argument("--duration", type=float, default=5.0, help="training episode length, s (the score uses the scenario's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--odd", action=argparse.BooleanOptionalAction, default=True, help="odd policy: no weight on the cosines, no bias")
    parser.add_argument("--out", required=True, help="policy file to write (.json or .npz)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    params = train(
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
    )
    elapsed = time.perf_counter() - started
    env = FurutaBenchEnv(args.scenario)
    scenario = env.scenario
    command = "python benchmarks/train_linear_policy.py " + " ".join(sys.argv[1:] if argv is None else argv)
    policy = Policy(
        (params[:, :-1],),
        (params[:, -1],),
        scenario.plant,
        env.layout.measurement_labels,
        env.layout.labels,
        info={
            "algorithm": "ARS V1-t (Mania et al. 2018)",
            "command": command,
            "seed": args.seed,
            "scenario": scenario.id,
            "train_seconds": round(elapsed, 1),
        },
    )
    scores = {}
    for name, factory in (("learned", policy_factory(policy)), ("lqr", load_controller("lqr")), ("zero", load_controller("zero"))):
        metrics = episode_metrics(run(scenario, factory, 0, controller_name=name), scenario)
        scores[name] = {key: metrics[key] for key in ("status", "success", "rms_alpha", "rms_theta_error", "control_effort_V2s")}
    policy = Policy(
        policy.weights,
        policy.biases,
        policy.device,
        policy.measurement_labels,
        policy.observation_labels,
        info={**policy.info, "scores_seed0": scores},
    )
    save_policy(args.out, policy)
    print(json.dumps({"out": args.out, "train_seconds": round(elapsed, 1), "scores": scores}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
