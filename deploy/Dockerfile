# The iibt binary, statically linked, in an image built from nothing: no
# registry is needed. deploy/smoke.sh builds the binary and this image
# (docs/DEPLOY.md); the build context holds only the binary and the
# passwd and group files of its one user.
FROM scratch
COPY iibt /iibt
COPY passwd group /etc/
USER 1000:1000
ENTRYPOINT ["/iibt"]
