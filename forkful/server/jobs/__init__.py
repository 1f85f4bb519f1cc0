"""Long work as jobs: workspace maps and transfers, and (on PostgreSQL) safety checks.

One interface, two runners: in the server's own process with SQLite, on procrastinate's
PostgreSQL queue and ``forkful worker`` processes otherwise (``job_queue.py``).
"""
