"""The task's world as plain data: scenes, demonstration scripts, perturbations, fault models and
recordings on disk. No simulator here — ``petrictl.sim`` and ``petrictl.learn`` both stand on it."""
