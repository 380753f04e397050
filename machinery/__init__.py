"""One run's machinery, none of the paper's math: the settings and their checks (config),
one experiment from pre-training to results files (experiment), the worker pool that
evaluates a population (pool), and files on disk (store)."""
