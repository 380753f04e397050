"""The labs of EXERCISES.md 5-7 with the reference answers: `python -m solutions.lab LAB ...`
takes the flags of `python -m exercises.lab` (final-position, switch-off, uwall)."""
import sys

from exercises import lab

if __name__ == "__main__":
    sys.exit(lab.main(answers="solutions", program="python -m solutions.lab"))
