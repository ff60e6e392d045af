# A sparse GP (SGPR, glx.models.SparseGPModel): Titsias' collapsed bound on n_inducing
# inducing inputs per output, chosen from the data by greedy variance selection; for
# long explorations. The rest as the exact GP (its transforms, targets, fallbacks).
defaults:
  - exact_gp
  - _self_
_target_: glx.models.SparseGPModel
n_inducing: 256          # M: inducing inputs per output (all data while N <= M: the exact GP)
