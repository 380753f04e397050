"""Classroom exercises for EXERCISES.md: stubs exN.py, checkers in checks.py run by check.py, lab.py runs."""
