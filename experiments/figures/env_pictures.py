"""One picture per registered environment for the documentation (``docs/assets/envs/``).

Each environment is made with ``render_mode="rgb_array"``, reset with seed 0 and stepped with
a fixed action (the baselines' "keep going": IDLE, hold, zero acceleration) for a few agent
steps, then rendered. Run from the repository root:

    .venv/bin/python experiments/figures/env_pictures.py
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import idmts_env  # noqa: E402, F401  (registers the ids)
from idmts_env.registration import ENV_IDS  # noqa: E402

OUT = Path(__file__).resolve().parents[2] / "docs" / "assets" / "envs"

SCENES: dict[str, tuple[dict, object, int]] = {
    # id: (config, action, agent steps before the picture)
    "idmts/highway-v1": ({"vehicles_count": 20}, 1, 4),
    "idmts/distraction-v1": ({"vehicles_count": 20}, 1, 4),
    "idmts/platoon-v1": ({"warmup": 60.0}, [0.0], 20),
    "idmts/workload-v0": ({}, 1, 30),
    "idmts/workload-v1": ({}, 1, 30),
    "idmts/sumo-v2": ({"warmup": 20.0}, [0.0], 10),
    "idmts/sumo-workload-v2": ({"warmup": 20.0, "task_rate": 0.5}, 1, 10),
    "idmts/highway-fast-v0": ({"vehicles_count": 20}, 1, 4),
}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    assert set(SCENES) == set(ENV_IDS), "every registered id needs a scene"
    for env_id, (cfg, action, steps) in SCENES.items():
        env = gym.make(env_id, config=cfg, render_mode="rgb_array")
        env.reset(seed=0)
        for _ in range(steps):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
        img = env.render()
        env.close()
        path = OUT / f"{env_id.split('/')[1]}.png"
        plt.imsave(path, img)
        print(f"{path.relative_to(OUT.parents[2])}: {img.shape[1]} x {img.shape[0]}")


if __name__ == "__main__":
    main()
