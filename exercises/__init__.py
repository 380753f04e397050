"""Classroom exercises for EXERCISES.md: stubs exN.py; the checkers in checker/ (its
docstring says which file holds exercise N's), run by check.py; lab.py runs the experiments."""
