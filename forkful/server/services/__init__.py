"""The services, one ``*_service.py`` per kind of work: teaching sessions, safety checks,
drivers, skills, feeding and plating runs, and what they share (the run board, the
automatic teacher, safety records, dataset files, STOP everywhere)."""
