from __future__ import annotations

from pathlib import Path

from forkful.server.config import Settings


def test_default_database_is_sqlite_in_the_data_dir(tmp_path: Path) -> None:
    s = Settings(data_dir=tmp_path)
    assert s.resolved_database_url() == f"sqlite:///{tmp_path.resolve()}/forkful.db"
    assert s.base_url() == "http://127.0.0.1:8000"


def test_secrets_from_files(tmp_path: Path) -> None:
    (tmp_path / "pw").write_text("s3cr3t\n")
    (tmp_path / "token").write_text("fk_given\n")
    s = Settings(database_url="postgresql://forkful@db:5432/forkful",
                 database_password_file=tmp_path / "pw", admin_token_file=tmp_path / "token",
                 host="0.0.0.0", public_url="https://robot.example/")
    assert s.resolved_database_url() == "postgresql://forkful:s3cr3t@db:5432/forkful"
    assert s.initial_admin_token() == "fk_given"
    assert s.base_url() == "https://robot.example"


def test_environment_variables(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setenv("FORKFUL_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("FORKFUL_MAX_UPLOAD_BYTES", "1234")
    s = Settings()
    assert s.data_dir == tmp_path and s.max_upload_bytes == 1234


def test_database_banner_hides_the_password() -> None:
    from forkful.server.storage.database import Database

    db = Database("postgresql://forkful:s3cr3t@127.0.0.1:1/forkful")
    assert "s3cr3t" not in db.safe_url and "***" in db.safe_url
    db.dispose()
