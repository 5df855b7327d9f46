"""Score one ablation run (a run folder under runs/ablation/) on the 20 held-out seeds of a
preset, paired against seed 0 of the full configuration, the constant gains and the base
(read from the cache of studies/residual_results.py):

    affenv-train --algo td3 --hyperparams agents/hyperparams/td3_impedance.yaml --seed 0 \
        --out runs/ablation --name no_base_state_seed0 \
        --env-kwargs '{"observe_base_state": false}' --no-final-eval
    python studies/residual_ablation.py no_base_state_seed0 train
"""
import json
import sys

from agents.compare import load_run
from agents.evaluation import TEST_SEEDS, evaluate_on_seeds, paired_comparison


def main() -> int:
    name, preset = sys.argv[1], sys.argv[2]
    model, cfg = load_run(f"runs/ablation/{name}", "best")
    res = evaluate_on_seeds(cfg["env_kwargs"], model, TEST_SEEDS, scenario=preset)
    with open(f"runs/ablation/{name}_{preset}.json", "w") as f:
        json.dump(res["per_seed"], f, default=float)

    def cached(label: str) -> list:
        with open(f"runs/eval_cache/{preset}__{label}__20.json") as f:
            return json.load(f)["per_seed"]

    print(json.dumps({
        "name": name, "preset": preset, "cost": res["summary"]["cost"],
        "vs_full": paired_comparison(res["per_seed"], cached("td3_impedance_seed_0")),
        "vs_constant": paired_comparison(res["per_seed"], cached("constant-gain_correction")),
        "vs_base": paired_comparison(res["per_seed"], cached("AFFTCFIC_alone"))}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
