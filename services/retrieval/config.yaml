# Retrieval tuning: weight profiles and matcher parameters (loaded by services.retrieval.domain.config).
# Weights multiply each feature group's z-scored squared distance (group layout: features.py).
# A change here takes effect at the next start-up; the FAISS indexes are rebuilt from the
# saved features with these weights (the weights in use are recorded in the manifest).

profiles:
  # Locomotion: follow the trajectory first, keep the feet coherent.
  locomotion:
    lower: 1.0
    trajectory: 2.0      # was 8 before the path follower; validation stories 8 / 4 / 2 / 1: trajectory
                         # 0.094 / 0.065 / 0.081 / 0.076 m, jerk p99 704 / 706 / 651 / 662, synthesized 21 / 18 /
                         # 16 / 15 %; the paper's circle 0.053 / 0.044 / 0.064 / 0.152 m. At 2 a small user
                         # database (5 walk takes) picked a take's standing start (7 s late, 0.93 m) until
                         # matching.min_speed_ratio kept locomotion picks moving
    upper: 0.3
    learned: 0.3
  # Actions: pose and motion style first (semantics come from the text stage), position last.
  action:
    lower: 1.0
    trajectory: 0.1
    upper: 1.0
    learned: 1.0

text:
  # Candidates = the top_k1 clips by similarity (every clip tied with the k-th kept: captions
  # repeat across many clips) but only those within `margin` of the best (text_index.rank_clips).
  top_k1:
    locomotion: 800        # large: the margin decides; "walk" keeps "walk and turn left/right"
    action: 48
  margin:
    locomotion: 0.35       # "walk and turn left/right" sit at 0.65-0.73 of "walk"; curves need them
    action: 0.0            # exact best only: MiniLM puts "wave the left hand" at 0.97 of "wave the
                           # right hand", and a single "kick" take must not drown among walks
  max_candidates: 800
  min_similarity: 0.5      # below: warn "no clip matches ..." and use the fallback text
  fallback_text:
    locomotion: walk       # a locomotion segment with no good match walks
    action: null           # null = keep the nearest captions' clips (the warning says which)
  cache_size: 4096         # query embeddings and candidate sets kept per text

semantic_tier:
  # The candidate set above is wide on purpose (curves need the turning walks), so the
  # trajectory weight alone would decide among "walk", "walk sadly" and "walk and turn left"
  # and the story's action and style got lost. The tier: the candidates whose own (first,
  # most specific) caption is within `margin` of the best such similarity, i.e. the clips
  # captioned exactly as the segment text (the scheduler writes the clip captions). The tier
  # is exempt from outlier removal. Each pick searches the tier first and keeps its result
  # unless the tier's best cost exceeds the whole set's best cost by more than
  #   relative * (whole set's best cost) + absolute,
  # in which case the whole set decides (as without a tier). Remove the section: no tier.
  margin:                  # MiniLM: "... to the left ..." vs "... to the right ..." 0.976-0.988
    locomotion: 0.005      # so the margin stays well below 0.01 (exact caption matches only)
    action: 0.005
  relative:                # with steering (matching.steer_max_deg 30); composition stories (30)
    locomotion: 2.0        # vs trajectory following (20 starts), relative 0.5 / 1 / 2 / 4:
    action: 1.0            # action 84 / 88 / 95 / 99 %, action+style 73 / 85 / 91 / 97 %,
                           # square 0.070 / 0.075 / 0.078 / 0.124 m, circle 0.055-0.057 m,
                           # wave ("walk", faster than any walk) 0.43 / 0.48 / 0.66 / 0.68 m
  absolute:                # (before steering) costs along a followed path are small: any slack
    locomotion: 0.0        # of 1 or more let straight clips cut the corners (circle +0.04 m at 5)
    action: 0.0

outliers:
  # A candidate clip is rejected when its descriptor (mean z-scored pose features over the
  # clip) lies further from the candidates' median descriptor than
  #   median(distance) + mad_threshold * 1.4826 * MAD(distance);
  # only when at least min_candidates remain.
  mad_threshold: 3.5
  min_candidates: 8

matching:
  top_k2: 32               # frames returned by the feature search
  choose_among: 3          # seeded random choice among the best distinct clips ...
  cost_tolerance: 0.25     # ... whose cost is within (1 + tolerance) * best cost
  step_frames: 15          # locomotion pick length (0.5 s); the last pick of a segment is shorter
  action_start_window: 20  # action picks start in the first frames of a clip (a whole gesture)
  min_action_frames: 30    # an action pick plays at least this many frames when the segment allows
  continue_tolerance: 1.0  # keep playing the current clip when its next frame costs <= (1 + this) * best;
                           # the path follower bends it. Validation stories, 0.3 / 1 / 3 / 10: synthesized
                           # share 32 / 21 / 15 / 13 %, trajectory 0.101 / 0.105 / 0.116 / 0.130 m; the
                           # paper's paths (5 starts) stay <= 0.10 m up to 1 (square 0.18 m at 3)
  steer_max_deg: 30        # turn a newly entered locomotion clip by up to this towards the plan (runs have no turns)
  steer_first_deg: 180     # the first clip of a locomotion segment: up to a full turn back
  steer_lookahead: 30      # ... so that its next 30 frames (1 s) head where the plan is then
  travel_offset_min_deg: 25  # a clip travelling > 25 deg off the plan's facing-to-route angle is turned by
                           # the difference (the "walk sideways" takes walk 10-55 deg off their facing, walks
                           # and turning walks within about 15)
  min_speed_ratio: 0.5     # a locomotion pick's clip moves >= 0.5x the wanted speed over its next second, if any found does
  rate_min: 0.75           # a segment with a stated speed (m/s, a pace word, a distance in a time) plays its
  rate_max: 1.3            # locomotion clips at up to 0.75-1.3x their captured speed to reach it (resampled
  rate_tolerance: 0.03     # in time, motioncore.playback_rate; rotations slerped); beyond, a warning
  index_stride: 2          # index every 2nd frame of a clip (matching at 15 Hz halves the search)

follow:
  # The path follower (path_follower.py): each frame the hip is pulled toward the route with
  # these half-lives (orangeduck/Motion-Matching's demo values), by at most
  # max_velocity_ratio * the clip's own speed + min_adjust_mps, and clamped to max_distance_m
  # of it, so it stays in the corridor the planner kept clear of obstacles.
  position_half_life_s: 0.1
  rotation_half_life_s: 0.2
  max_velocity_ratio: 0.5
  min_adjust_mps: 0.05
  max_distance_m: 0.15
  max_turn_dps: 120        # yaw correction rate limit
  max_turn_accel_dps2: 720 # ... reached in 1/6 s: a yaw rate that jumps turns every joint at once (jerk)
  min_progress_ratio: 0.3  # progress along the route never slower than 0.3x the segment's speed
  pace_ratio: 0.1          # pull along the route toward the segment's pace, <= this x the clip's speed
                           # (paper paths, 50 starts, 0 / 0.1 / 0.25: square 0.117 / 0.062 / 0.058 m;
                           # validation stories trajectory 0.110 / 0.094 / 0.090 m, foot skate 0.190 / 0.191 / 0.194)
  pace_half_life_s: 0.5

arrival:
  radius_m: 0.1            # a locomotion segment ends when the hip is this close to its end point (the
                           # transition into the next clip moves it by a few cm; arrived = within 0.2 m)
  anchor_radius_m: 0.19    # an action's hip is held within this of its place: under the 0.2 m a plan's
                           # "no travel" allows (0.25: three sword slashes drifted 0.25 m); validation
                           # stories 0.25 / 0.19: drift p95 0.25 / 0.19 m, foot skate 0.1854 / 0.1865
  max_time_factor: 2.0     # ... or, with a warning, after 2x its planned time + extra_s
  extra_s: 3.0
  far_cost: 50             # a pick costing more than this says so in its report (typical: 0.1-2)
