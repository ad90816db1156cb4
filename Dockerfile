# syntax=docker/dockerfile:1
# Multi-stage build of the one rheosweep binary (the same `cargo build --release` as the README).
FROM rust:1-slim-bookworm AS builder
WORKDIR /src
COPY Cargo.toml Cargo.lock rustfmt.toml ./
COPY crates ./crates
COPY src ./src
COPY migrations ./migrations
COPY configs ./configs
COPY web ./web
RUN cargo build --release --locked --bin rheosweep

FROM debian:bookworm-slim
# A font for the text of PNG plots (`reproduce`, `bench accuracy`; SVGs need none).
RUN apt-get update \
    && apt-get install -y --no-install-recommends fonts-dejavu-core=2.37-6 \
    && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 rheosweep \
    && useradd --system --uid 10001 --gid 10001 --home-dir /data --shell /usr/sbin/nologin rheosweep \
    && mkdir -p /data /app/configs \
    && chown rheosweep /data
COPY --from=builder /src/target/release/rheosweep /usr/local/bin/rheosweep
COPY configs /app/configs
WORKDIR /app
# Numeric, so that the host and orchestrators can resolve it without the image's passwd.
USER 10001:10001
VOLUME ["/data"]
EXPOSE 8080
ENV RHEOSWEEP_SERVER=http://127.0.0.1:8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 CMD ["rheosweep", "health"]
ENTRYPOINT ["rheosweep"]
CMD ["serve", "--config", "/app/configs/production.toml"]
