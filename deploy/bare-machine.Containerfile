# A bare Debian 12 machine that runs only the README's two commands.
# Used by deploy/check-bare-machine.sh; any install step the README commands
# miss fails here. BASE defaults to the public image; the check script passes
# a locally made one where no registry is reachable.
ARG BASE=docker.io/library/debian:bookworm
FROM ${BASE}
COPY . /src
WORKDIR /src
# README command 2: the test suite (set-up included).
RUN ./run.sh test
# README command 1: the demonstration (set-up included).
RUN ./run.sh demo
