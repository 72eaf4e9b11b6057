# The headless runner in a container (for the Kubernetes Indexed Job in
# deploy/k8s/): build the binary, then a slim runtime with the shipped
# assets. `docker build -t bto-sim .`, then e.g.
#   docker run --rm bto-sim headless /opt/bto-sim/assets/scenarios/ --jobs 2
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --bin bto-sim

FROM debian:bookworm-slim
# libudev and libxkbcommon are loaded by the app's window and input
# backends; the headless runner opens no window, but the binary is one.
RUN apt-get update \
    && apt-get install -y --no-install-recommends libudev1 libxkbcommon0 ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/bto-sim /usr/local/bin/bto-sim
COPY assets /opt/bto-sim/assets
ENV BTO_SIM_ASSETS=/opt/bto-sim/assets
WORKDIR /work
ENTRYPOINT ["bto-sim"]
CMD ["headless", "/opt/bto-sim/assets/scenarios/", "--jobs", "2"]
