# Independent exact GPs, SE-ARD + signal variance + noise (eq. 2), exact MLL (eq. 3).
_target_: glx.models.ExactGPModel
target: next             # next (paper) | delta
drop_invariant: false    # true: leave the system's invariant dims (cart-pole y) out of the input
lengthscale_bounds: [0.05, 50.0]   # inputs scaled to [-1, 1] by fixed bounds
outputscale_bounds: [1.0e-3, 1.0e3]  # outputs divided by their RMS
noise_bounds: [1.0e-6, 1.0e-1]
fit_maxiter: 500
fitter: batched          # batched: each output its own L-BFGS-B problem (glx) | botorch: fit_gpytorch_mll
fit_starts: 3            # batched fitter: starts per output (initial, previous fit, random)
fit_warm_above: 500      # past this N a refit starts from the previous fit alone (benchmarks/results/fit_starts.md)
