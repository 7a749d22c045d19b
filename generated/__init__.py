"""Generated model files, one folder per model: see ``biogait regenerate``."""
