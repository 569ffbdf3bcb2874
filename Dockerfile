# The dashboard, as README's serve command runs it: bash scripts/serve (port 5006).
FROM python:3.11-slim
WORKDIR /srv/tethermodel
COPY . .
# the set-up half of scripts/serve, at build time, so the container starts offline
RUN python3 -m venv .venv && .venv/bin/python -m pip install --no-cache-dir -e . \
    && .venv/bin/python -c "import app.server as s; s.warm()"
EXPOSE 5006
HEALTHCHECK CMD .venv/bin/python -c "import urllib.request as u; u.urlopen('http://127.0.0.1:5006/liveness', timeout=5)"
CMD ["bash", "scripts/serve"]
