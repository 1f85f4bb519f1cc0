"""Storage: SQLAlchemy 2 models and the engine (SQLite by default, PostgreSQL by URL)."""
