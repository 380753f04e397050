"""Classroom exercises for EXERCISES.md: stubs exN.py; checkers in checks_*.py, collected in
checks.py (its docstring says which file holds exercise N's) and run by check.py; lab.py runs."""
