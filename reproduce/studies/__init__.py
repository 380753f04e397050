"""Studies beyond the paper's tables: Case II's escape (escape, a package with its command),
the robots' goal velocities (velocities), Swimmer's return scale (swimmer_scale), the
complex case's novelty (complex_novelty).  Each runs as `python -m reproduce.studies.NAME`."""
