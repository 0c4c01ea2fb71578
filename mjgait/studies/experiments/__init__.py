"""Single experiments beyond the sweep machinery: the swing-leg experiments of the paper's discussion,
the walk studies (perturbed walks, robustness) and the engine cross-check."""
