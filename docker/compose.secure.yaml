# DDS Security for docker/compose.yaml (docs/docker.md, docs/security.md): every peer mounts
# the keystore TEVIR_KEYSTORE_DIR (made by scripts/make-keystore) read-only and takes its
# role's enclave from it.
#
#   TEVIR_KEYSTORE_DIR=$PWD/keys docker-compose -f docker/compose.yaml \
#     -f docker/compose.secure.yaml up
x-keystore: &keystore
  environment:
    TEVIR_KEYSTORE: /keys
  volumes:
    - ${TEVIR_KEYSTORE_DIR:?set TEVIR_KEYSTORE_DIR to a keystore folder}:/keys:ro

services:
  server: *keystore
  sim: *keystore
  worker: *keystore
  eval: *keystore
