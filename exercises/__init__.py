"""Classroom exercises for EXERCISES.md: stubs exN.py, checkers in check.py, lab.py runs."""
