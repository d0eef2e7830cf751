# The whole system on one machine (docs/docker.md): the reward server, a sim bridge, an RL
# worker and a reward-quality evaluation, as containers of the image docker/Dockerfile makes.
# Host networking, so that DDS discovery (multicast on the interface) works as without
# containers; every peer uses the same domain and tag, which the environment can change:
#
#   TEVIR_DOMAIN=0 TEVIR_TAG=compose docker-compose -f docker/compose.yaml up
#
# With DDS Security, add docker/compose.secure.yaml: each peer then takes its role's enclave
# (server, sim, worker, eval) from the keystore TEVIR_KEYSTORE_DIR (scripts/make-keystore).
#
# The server's model is a volume (filled from the image at first use; put another bundle
# there to serve it), and so are its saved state (RND per task, plans and pointers for a
# restart) and the runs' outputs.
services:
  server:
    image: ${TEVIR_IMAGE:-tevir:latest}
    network_mode: host
    command:
      - sh
      - -c
      - >-
        exec tevir-server serve --config reward_server/config/docker.yaml
        --domain ${TEVIR_DOMAIN:-0} --tag ${TEVIR_TAG:-compose} --log-level info
        $${TEVIR_KEYSTORE:+--keystore $$TEVIR_KEYSTORE --enclave server}
    volumes:
      - models:/opt/tevir/models
      - state:/var/lib/tevir
    stop_grace_period: 30s
    healthcheck:
      # Healthy once its heartbeat (ServerStatus) is heard on the domain.
      test:
        - CMD-SHELL
        - >-
          tevir-server status --domain ${TEVIR_DOMAIN:-0} --tag ${TEVIR_TAG:-compose}
          --timeout 3 $${TEVIR_KEYSTORE:+--keystore $$TEVIR_KEYSTORE --enclave eval}
      interval: 5s
      timeout: 10s
      retries: 12
      start_period: 10s
    restart: unless-stopped

  sim:
    image: ${TEVIR_IMAGE:-tevir:latest}
    network_mode: host
    # sim/0 and sim/1 for the worker, sim/2 for the evaluation.
    command:
      - sh
      - -c
      - >-
        exec tevir-sim serve --prefix sim --envs 3 --max-steps ${TEVIR_MAX_STEPS:-150}
        --domain ${TEVIR_DOMAIN:-0} --tag ${TEVIR_TAG:-compose}
        $${TEVIR_KEYSTORE:+--keystore $$TEVIR_KEYSTORE --enclave sim}
    restart: unless-stopped

  worker:
    image: ${TEVIR_IMAGE:-tevir:latest}
    network_mode: host
    depends_on:
      server: {condition: service_healthy}
      sim: {condition: service_started}
    # SAC on the state, rewarded by TeViR from the views (docs/rl.md); --resume goes on from
    # the checkpoint of a run the container left.
    command:
      - sh
      - -c
      - >-
        exec tevir-rl train --config clients/rl/config/default.yaml --connect
        --domain ${TEVIR_DOMAIN:-0} --tag ${TEVIR_TAG:-compose} --prefix sim --envs 2
        --task ${TEVIR_TASK:-drawer-open} --mode tevir --steps ${TEVIR_RL_STEPS:-20000}
        --max-episode-steps ${TEVIR_MAX_STEPS:-150} --random-steps ${TEVIR_RL_RANDOM_STEPS:-4000}
        --eval-every ${TEVIR_RL_EVAL_EVERY:-10000} --eval-episodes ${TEVIR_RL_EVAL_EPISODES:-10}
        --out /var/lib/tevir/runs/rl --resume
        $${TEVIR_KEYSTORE:+--keystore $$TEVIR_KEYSTORE --enclave worker}
    volumes:
      - runs:/var/lib/tevir/runs

  eval:
    image: ${TEVIR_IMAGE:-tevir:latest}
    network_mode: host
    depends_on:
      server: {condition: service_healthy}
      sim: {condition: service_started}
    # Reward quality on the running server: expert against random episodes.
    command:
      - sh
      - -c
      - >-
        exec tevir-eval --config reward_server/config/default.yaml --connect
        --domain ${TEVIR_DOMAIN:-0} --tag ${TEVIR_TAG:-compose} --sim-source sim/2
        --tasks ${TEVIR_EVAL_TASKS:-drawer-open,button-press}
        --episodes ${TEVIR_EVAL_EPISODES:-2} --behaviours expert,random
        --max-steps ${TEVIR_MAX_STEPS:-150} --out /var/lib/tevir/runs/eval
        $${TEVIR_KEYSTORE:+--keystore $$TEVIR_KEYSTORE --enclave eval}
    volumes:
      - runs:/var/lib/tevir/runs

volumes:
  models:
  state:
  runs:
