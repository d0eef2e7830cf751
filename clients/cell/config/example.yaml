# A tevir-cell config (docs/robot-cell.md, "The cell config"): three cameras of a ROS 2 cell,
# a fixed instruction, an episode per operator "start", rewards on /tevir/reward.
#   build/bin/tevir-cell check --config clients/cell/config/example.yaml
#   build/bin/tevir-cell run --config clients/cell/config/example.yaml
source: cell-1                 # the tevir source: unique among the peers of the domain
task: drawer-open              # the server's task (θ, α, view weights)
text: "Open a drawer."         # or instruction_topic: /tevir/instruction (std_msgs/String)
plan_seed: 0                   # 0: the server's per-episode seed
views:                         # the server's view name: the camera's ROS topic
  left: /cam_left/image_raw                  # sensor_msgs/Image
  top: {topic: /cam_top/image_raw/compressed, min_gap_s: 0.032}  # CompressedImage (JPEG/PNG)
  close: /wrist/image_raw
camera_qos: sensor_data        # or default (reliable)
sync: {queue_size: 10, max_interval_s: 0.1, age_penalty: 0.1}
image: {width: 64, height: 64, resize: center_crop, interpolation: area, jpeg_reduced_decode: true}
episode:
  start: operator              # first_set | operator | tevir_task
  operator_topic: /tevir/episode   # std_msgs/String "start" / "stop"
  timeout_s: 60                # an episode ends this long after its first set (0: never)
  max_steps: 0                 # or after this many sets (0: never)
outputs:
  reward: /tevir/reward              # tevir_msgs/Reward, stamped with the set's header
  reward_total: /tevir/reward_total  # std_msgs/Float32
  status: /tevir/cell_status         # std_msgs/String, JSON diagnostics
  frame_id: tevir_cell
camera_timeout_s: 0.5          # a camera silent this long is reported stopped
status_period_s: 1.0
ros: {domain_id: 0, interface: lo}     # ROS_DOMAIN_ID; lo for ROS_LOCALHOST_ONLY=1
tevir: {domain_id: 0, interface: lo}   # the reward server's domain
