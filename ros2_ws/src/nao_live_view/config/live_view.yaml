live_view:
  ros__parameters:
    host: 127.0.0.1             # loopback only; another address exposes every topic to anyone who reaches it
    port: 8765
    rediscover_period_s: 1.0    # how often the graph is looked up for new, retyped and vanished topics
    message_backlog_size: 1024  # per client; the oldest message is dropped when a client falls behind
    executor: events            # or single_threaded (rclpy's SingleThreadedExecutor: twice the CPU per message)
    tf_topic: /tf               # the channel of the Foxglove FrameTransforms (map -> odom -> base_link -> laser)
