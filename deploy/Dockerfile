# The iibt binary in an image built from nothing: no registry is needed.
# deploy/smoke.sh makes the build context: rootfs/ holds /iibt, the
# passwd and group files of its one user, and, for a binary that is not
# statically linked, the shared libraries it needs at their paths
# (docs/DEPLOY.md).
FROM scratch
COPY rootfs/ /
USER 1000:1000
ENTRYPOINT ["/iibt"]
