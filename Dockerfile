# vvc on Debian 12 (bookworm). Keep the package list in lockstep with
# scripts/setup.sh (the Dockerfile runs that very script).
FROM debian:bookworm
WORKDIR /src/vvc
COPY scripts/setup.sh scripts/setup.sh
RUN bash scripts/setup.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN bash scripts/build.sh
ENV PATH=/src/vvc/build/bin:$PATH
CMD ["powerflow", "--builtin", "ieee33"]
