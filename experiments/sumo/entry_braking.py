"""Hard braking right after entry: how many controlled vehicles of the examples brake below
-3 m/s2 within 3 s of entering (their law's command), with ``ngsim_i80`` IDMTS drivers.

For each of ``--example road merge grid`` and each seed, one 300 s run under the defaults;
prints, per run, the vehicles braking below -3 m/s2 within 3 s of entry out of those that
entered, and the summary's hard-braking events, ``decel_capped`` and ``entry_capped``.
Compare with an earlier commit by running this script with that commit's package first on
``PYTHONPATH`` (``git worktree add /tmp/base REV``; ``PYTHONPATH=/tmp/base python
experiments/sumo/entry_braking.py``). Run: ``python experiments/sumo/entry_braking.py [--seeds
1 2 3]``.
"""

from __future__ import annotations

import argparse
import tempfile

from idmts_env.sumo import SumoSimulation, example, parse_control, sumo_args


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--examples", nargs="+", default=["road", "merge", "grid"])
    args = ap.parse_args()
    print("| example | seed | braking below -3 m/s2 within 3 s of entry | hard braking | "
          "decel_capped | entry_capped |\n|---|---|---|---|---|---|")
    for name in args.examples:
        for seed in args.seeds:
            with tempfile.TemporaryDirectory() as tmp:
                sc = example(name, tmp)
                with SumoSimulation(sumo_args(sc.net, sc.routes, extra=["--no-warnings"]),
                                    [parse_control("car=idmts:ngsim_i80")], seed=seed) as sim:
                    entered: dict[str, float] = {}
                    worst: dict[str, float] = {}
                    while sim.time < 300.0:
                        sim.step()
                        for vid, a in zip(sim.last["id"], sim.last["acc"].tolist(),
                                          strict=True):
                            t0 = entered.setdefault(vid, sim.time)
                            if sim.time - t0 <= 3.0:
                                worst[vid] = min(worst.get(vid, 0.0), a)
                    s = sim.summary()
            hard = sum(w < -3.0 for w in worst.values())
            print(f"| {name} | {seed} | {hard} of {len(worst)} | {s['hard_braking']} | "
                  f"{s['decel_capped']} | {s['entry_capped']} |", flush=True)


if __name__ == "__main__":
    main()
