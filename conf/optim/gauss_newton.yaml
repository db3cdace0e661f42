# Levenberg-Marquardt steps on the stages' least-squares losses (airr.fit.optimiser.GaussNewton).
defaults:
  - gauss_newton_schema
_target_: airr.fit.optimiser.GaussNewton
_partial_: true
lr: 1.0
max_step: 0.3         # largest change of log a or log c_mm per step
fd_step: 0.02         # forward-difference step of J (log-parameter)
xtol: 0.001
damping: 0.001
secant: true          # Broyden updates of the metric from the trial steps (no extra render)
gradient: autograd    # reverse-mode loss gradient through render + surrogate MTF (end to end);
                      # differences: 2 J^T r with the difference Jacobian, no backward pass;
                      # jvp: exact Jacobian by forward-mode autograd at every accepted step
