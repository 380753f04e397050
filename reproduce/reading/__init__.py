"""Reading results: a result set that never mixes (resultset), its statistics (stats), the
paper's tables and figures (tables), the claims judged by one rule (claims), the verdict
blocks of README and docs/report.md (verdicts), what picking runs does (selection).
Commands: `python -m reproduce.reading.tables`, `.claims`, `.verdicts`, `.selection`."""
