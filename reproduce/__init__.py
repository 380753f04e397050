"""The reproduction study, by kind: the paper's protocol (protocol: `run.py --table N`),
reading results (reading/), studies beyond the tables (studies/), speed and cost (speed/),
pictures of the weights (pictures), and the shell recipes that made every committed
result (recipes/, with the map of results/ in recipes/README.md).  Every module with a
command line runs as `python -m reproduce.<path>`."""
