"""Skills: what was taught and improved, as the motions tasks perform (issue 14)."""
