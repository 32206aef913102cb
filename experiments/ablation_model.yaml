# @package _global_
# Ablation: which model is tested. The lab tested the weights of its best training episode
# (eval.model=best); the usual alternative is the final weights. Every run tests both already
# (summary.json's eval_by_model); this experiment makes the final model the selected one, so the
# four REINFORCE cells x seeds 0-9 differ from experiments/study.yaml in eval.model only. Their
# training is the study's, byte for byte (the same groups of seeds).
#   python -m rllab3 -m +experiment=ablation_model      (or: make ablations)
experiment_name: ablation_model

eval:
  model: final

hydra:
  sweeper:
    params:
      +cell: reinforce_none,reinforce_constant,reinforce_normalized,reinforce_value
      seed: range(0,10)
