# tevir in two stages (docs/docker.md): `build` installs the Debian build dependencies and
# compiles the peers; `runtime` holds only their shared libraries, the binaries, the Python
# package, the configs and the default model. No registry is needed: both start from the base
# image scripts/docker-base makes with debootstrap.
#
#   docker build --network host -f docker/Dockerfile -t tevir:latest .
ARG BASE=tevir/debian12:base

FROM ${BASE} AS build
COPY scripts/install-deps /src/scripts/install-deps
RUN /src/scripts/install-deps && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
ARG JOBS=2
# Release, without the tests; only the peers a deployment runs, and the Python package.
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTEVIR_BUILD_TESTS=OFF \
      -DTEVIR_WERROR=OFF > /dev/null \
 && cmake --build build -j "${JOBS}" --target tevir-server tevir-sim tevir-eval tevir-rl \
      tevir-bag tevir-cell tevir_python \
 && mkdir -p /stage/opt/tevir/bin \
 && cp build/bin/tevir-server build/bin/tevir-sim build/bin/tevir-eval build/bin/tevir-rl \
      build/bin/tevir-bag build/bin/tevir-cell /stage/opt/tevir/bin/ \
 && strip /stage/opt/tevir/bin/* \
 && DESTDIR=/stage cmake --install build --component python --prefix /usr/local \
 && strip /stage/usr/local/lib/python3*/dist-packages/tevir/*.so \
 && mkdir -p /stage/opt/tevir/reward_server /stage/opt/tevir/clients/rl \
 && cp -r reward_server/config /stage/opt/tevir/reward_server/ \
 && { cat reward_server/config/default.yaml; \
      printf '%s\n' '# docker/Dockerfile: the state a restarted container goes on from, on a volume' \
        'rnd: {dir: /var/lib/tevir/rnd}' 'state: {dir: /var/lib/tevir/state}'; } \
      > /stage/opt/tevir/reward_server/config/docker.yaml \
 && cp -r clients/rl/config /stage/opt/tevir/clients/rl/ \
 && cp -r models /stage/opt/tevir/

FROM ${BASE} AS runtime
# The shared libraries the peers load, and Mesa's surfaceless EGL for headless rendering.
# Without the packages' documentation, manual pages and translations (about 100 MB; the
# copyright files stay).
RUN printf '%s\n' 'path-exclude=/usr/share/doc/*' 'path-include=/usr/share/doc/*/copyright' \
      'path-exclude=/usr/share/man/*' 'path-exclude=/usr/share/locale/*' \
      'path-exclude=/usr/share/info/*' > /etc/dpkg/dpkg.cfg.d/90-tevir-slim \
 && apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libtorch1.13 libopenblas0-pthread libopencv-core406 libopencv-imgproc406 \
      libopencv-imgcodecs406 libmujoco2.2.2 libddsc0debian libyaml-cpp0.7 libspdlog1.10 \
      libsqlite3-0 liblz4-1 libzstd1 libegl1 libegl-mesa0 libgl1 libopengl0 libgl1-mesa-dri \
      python3 python3-numpy \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb
COPY --from=build /stage/ /
ENV PATH=/opt/tevir/bin:$PATH
WORKDIR /opt/tevir
# The server's state (RND, shards) and run outputs go on volumes (docker/compose.yaml).
VOLUME ["/var/lib/tevir"]
CMD ["tevir-server", "--help"]
