# The dashboard, as README's serve command runs it: bash scripts/serve (port 5006).
FROM python:3.11-slim
WORKDIR /srv/tethermodel
COPY . .
# the set-up half of scripts/serve, at build time, so the container starts offline
RUN python3 -m venv .venv && .venv/bin/python -m pip install --no-cache-dir -e ".[dashboard]" \
    && .venv/bin/python -c "import app.server as s; s.warm()"
EXPOSE 5006
HEALTHCHECK CMD .venv/bin/python -c "import urllib.request as u; u.urlopen('http://127.0.0.1:5006/liveness', timeout=5)"
# all interfaces (the container's port is published); websockets from localhost:5006, the
# published port on the host. For a team host name or a proxy, run the image with
#   bash scripts/serve --address 0.0.0.0 --allow-websocket-origin review.example:443
# and -e BOKEH_SECRET_KEY=... to keep session signatures across restarts.
CMD ["bash", "scripts/serve", "--address", "0.0.0.0"]
