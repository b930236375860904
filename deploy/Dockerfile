# One image for every MobileUse process (the role is chosen by the compose `command`).
# Build from the repository root: docker build -f deploy/Dockerfile -t mobileuse .
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --workspace --bins \
    && mkdir /out \
    && find target/release -maxdepth 1 -type f -executable -name 'mobileuse*' -exec cp {} /out/ \;

FROM debian:bookworm-slim
RUN apt-get update \
    && apt-get install -y --no-install-recommends adb ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /out/ /usr/local/bin/
ENV RUST_LOG=info
CMD ["mobileuse", "--help"]
