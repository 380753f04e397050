"""Speed and cost: a generation's seconds (benchmark), its distance from its own arithmetic
(limit), the CPU-hours of the protocol (cost).  `python -m reproduce.speed.NAME`."""
