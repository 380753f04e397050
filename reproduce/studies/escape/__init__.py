"""The Case II escape study: does a run get round the square?  command (the command line,
`python -m reproduce.studies.escape`), runs (one run and what it measures), tables (its
tables), remedies (what lets -N escape).  docs/case2.md reads it."""
