# RailCorr image: the solver, the API and the worker (one image, three commands).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 \
    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 \
    NUMBA_CACHE_DIR=/var/cache/railcorr/numba

WORKDIR /app
# Dependencies first (pinned in pyproject.toml), so code edits reuse this layer.
COPY pyproject.toml README.md ./
COPY worker/railcorr/__init__.py worker/railcorr/__init__.py
RUN pip install --no-cache-dir --upgrade pip \
 && python -c "import tomllib; d = tomllib.load(open('pyproject.toml', 'rb')); open('/tmp/req.txt', 'w').write('\n'.join(d['project']['dependencies']))" \
 && pip install --no-cache-dir -r /tmp/req.txt

COPY worker worker
COPY backend backend
COPY frontend frontend
RUN pip install --no-cache-dir --no-deps . \
 && useradd --create-home --uid 1000 railcorr \
 && mkdir -p /var/lib/railcorr /var/cache/railcorr/numba \
 && chown -R railcorr /var/lib/railcorr /var/cache/railcorr

# The dashboard is served from here (the package is installed, not the checkout).
ENV RAILCORR_FRONTEND_DIR=/app/frontend
USER railcorr
EXPOSE 8000
CMD ["uvicorn", "railcorr_api.api:app", "--host", "0.0.0.0", "--port", "8000"]
