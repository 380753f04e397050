"""The reproduction study: the paper's protocol (protocol), its tables, figures and claims
(tables, claims, pictures), what it costs (benchmark, cost), the Case II escape study
(escape, escape_runs, escape_tables, remedies), and the shell scripts that ran each
committed result in results/.  Every module with a command line runs as
`python -m reproduce.NAME`."""
