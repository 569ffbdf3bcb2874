"""The tethermodel dashboard (Panel). State lives in :mod:`app.state` (no Panel import)."""
