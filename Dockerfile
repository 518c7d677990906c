# telar: the cloth simulation server.
#   docker build -t telar .
#   docker run --rm -p 8080:8080 -v telar-data:/data telar
# Build stage: the release binary (x86 builds target x86-64-v3, see .cargo/config.toml).
FROM rust:1-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY .cargo .cargo
COPY src src
# Cargo.toml names the benchmarks; cargo reads their files' presence.
COPY benches benches
# Embedded in the binary: the viewer and the plots' font.
COPY static static
COPY assets assets
# Symbols stay (a panic's backtrace names its functions); line tables go: the image is 28 MB smaller.
ENV CARGO_PROFILE_RELEASE_STRIP=debuginfo
# The release profile of Cargo.toml (opt-level 3, one codegen unit, thin LTO) unless the
# build is given others: CI's container check passes quicker ones
# (scripts/container-check.sh), as it tests the image's behaviour, not its speed.
ARG CARGO_PROFILE_RELEASE_CODEGEN_UNITS=1
ARG CARGO_PROFILE_RELEASE_LTO=thin
ARG CARGO_PROFILE_RELEASE_OPT_LEVEL=3
RUN cargo build --release --locked

# Runtime: the binary and the API description, a non-root user, /data as a volume.
FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --user-group --home-dir /data --no-create-home telar \
 && mkdir -p /data \
 && chown telar:telar /data
COPY --from=build /src/target/release/telar /usr/local/bin/telar
COPY api /usr/share/telar/api
# Reachable from outside the container, so API tokens are required: pass
# the admin token as TELAR_ADMIN_TOKEN=telar_admin_<secret> (docs/deploy.md).
ENV TELAR_ADDR=0.0.0.0:8080 \
    TELAR_DATA_DIR=/data \
    TELAR_AUTH=tokens
# Numeric, so that Kubernetes can check runAsNonRoot against it.
USER 10001:10001
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=15s --timeout=3s --start-period=5s --retries=3 CMD ["telar", "healthcheck"]
ENTRYPOINT ["telar"]
CMD ["serve", "--addr", "0.0.0.0:8080"]
