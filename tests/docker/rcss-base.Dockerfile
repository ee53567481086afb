# A stand-in for a team's image (docs/docker.md#rcssserver-and-the-teams-in-the-worker-image),
# for container_test.sh: an rcssserver-compatible server and a team at the paths such an image
# keeps them, on Debian 12. tests/fakes' binaries are enough here (they need only libstdc++,
# which every Debian image has); a team's image holds rcssserver and its own teams there.
# Build context: a directory holding fake_rcssserver and fake_team.
FROM debian:bookworm-slim
COPY fake_rcssserver /usr/local/bin/rcssserver
COPY fake_team /opt/teams/kicker/start
