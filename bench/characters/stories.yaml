# The several-characters benchmark of `storymotion eval characters`: stories with two
# to four characters in the example scenes (examples/scenes/<scene>.json), planned by the
# scheduler (Scheduler.plan_story) and scored at plan level by evaluation/characters.py:
#   verbs:   {who, action?, location?}: the character `who` has a segment with that action
#            (a name, or a list of names) and / or at that place; right when it is in who's track
#   meets:   [a, b, place]: a 'meet' interaction between a and b (either way round) at place;
#            their walks end within 0.5 s of each other
#   follows: [follower, leader]: a 'follow' interaction
#   faces:   [who, other]: a 'face' interaction (bows to / waves at)
#   characters: the cast, in order of first mention
# Splits: `split: validation` stories are for tuning; `split: test` is the frozen test split,
# pinned by its SHA-256 in evaluation/characters.py (report it, never tune on it, never edit it:
# add new stories instead). Written before the planner was tuned on any of them.
about: several-characters benchmark, issue 25
stories:
  - id: v01-wait-while-run-meet
    split: validation
    scene: park
    text: "Anna waits at the bench while Ben runs to the fountain; then they meet at the gate."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: stand, location: bench}, {who: Ben, action: run, location: fountain}]
    meets: [[Anna, Ben, gate]]
  - id: v02-follow
    split: validation
    scene: park
    text: "Anna walks to the kiosk. Ben follows her."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: kiosk}]
    follows: [[Ben, Anna]]
  - id: v03-old-man-child
    split: validation
    scene: park
    text: "The old man walks slowly to the bench. A child runs to the playground and waves at the old man."
    characters: [the old man, a child]
    verbs: [{who: the old man, action: walk, location: bench}, {who: a child, action: run, location: playground}, {who: a child, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    faces: [[a child, the old man]]
  - id: v04-pronouns
    split: validation
    scene: plaza
    text: "Leo walks to the clock tower. Mia jogs to the cafe. He bows and she waves."
    characters: [Leo, Mia]
    verbs: [{who: Leo, action: walk, location: clock tower}, {who: Mia, action: run, location: cafe}, {who: Leo, action: bow}, {who: Mia, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
  - id: v05-after-leaves
    split: validation
    scene: park
    text: "Anna walks to the pond. After Anna leaves, Ben walks to the statue and kicks twice."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: pond}, {who: Ben, action: walk, location: statue}, {who: Ben, action: kick}]
  - id: v06-walk-to-person
    split: validation
    scene: park
    text: "Ben walks to the oak tree. Anna walks to Ben and bows to him."
    characters: [Ben, Anna]
    verbs: [{who: Ben, action: walk, location: oak tree}, {who: Anna, action: bow}]
    faces: [[Anna, Ben]]
  - id: v07-three-meet
    split: validation
    scene: plaza
    text: "Leo runs to the market stall. Mia walks to the library. Sam dances for five seconds. Then they meet at the stage."
    characters: [Leo, Mia, Sam]
    verbs: [{who: Leo, action: run, location: market stall}, {who: Mia, action: walk, location: library}, {who: Sam, action: [dance-short, dance-long]}]
    meets: [[Leo, Mia, stage], [Leo, Sam, stage]]
  - id: v08-the-other
    split: validation
    scene: park
    text: "Anna walks to the flower bed and Ben walks to the fountain. Anna waves. The other bows."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: flower bed}, {who: Ben, action: walk, location: fountain}, {who: Anna, action: [wave-right-hand, wave-left-hand, wave-both-hands]}, {who: Ben, action: bow}]
  - id: v09-meanwhile
    split: validation
    scene: dojo
    text: "Kenji walks to the mat and punches three times. Meanwhile, Yuki walks to the gong. Then Yuki bows to Kenji."
    characters: [Kenji, Yuki]
    verbs: [{who: Kenji, action: walk, location: mat}, {who: Kenji, action: punch}, {who: Yuki, action: walk, location: gong}, {who: Yuki, action: bow}]
    faces: [[Yuki, Kenji]]
  - id: v10-meets-named
    split: validation
    scene: park
    text: "Anna meets Ben at the fountain. They wave at each other. Then Ben runs to the gate."
    characters: [Anna, Ben]
    verbs: [{who: Ben, action: run, location: gate}, {who: Anna, action: [wave-right-hand, wave-left-hand, wave-both-hands]}, {who: Ben, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    meets: [[Anna, Ben, fountain]]
  - id: v11-four
    split: validation
    scene: plaza
    text: "Anna walks to the cafe. Ben runs to the bus stop. Carl walks to the bike rack. Dana dances at the stage for six seconds."
    characters: [Anna, Ben, Carl, Dana]
    verbs: [{who: Anna, action: walk, location: cafe}, {who: Ben, action: run, location: bus stop}, {who: Carl, action: walk, location: bike rack}, {who: Dana, action: [dance-short, dance-long], location: stage}]
  - id: v12-same-place
    split: validation
    scene: park
    text: "Anna and Ben walk to the kiosk. Then Anna waves and Ben bows."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: kiosk}, {who: Ben, action: walk, location: kiosk}, {who: Anna, action: [wave-right-hand, wave-left-hand, wave-both-hands]}, {who: Ben, action: bow}]
  - id: t01-woman-man
    split: test
    scene: park
    text: "A woman walks to the pond. A man runs to the statue. She waves at him and he bows."
    characters: [a woman, a man]
    verbs: [{who: a woman, action: walk, location: pond}, {who: a man, action: run, location: statue}, {who: a woman, action: [wave-right-hand, wave-left-hand, wave-both-hands]}, {who: a man, action: bow}]
    faces: [[a woman, a man]]
  - id: t02-follow-to
    split: test
    scene: plaza
    text: "Mia walks to the bus stop and Leo follows her."
    characters: [Mia, Leo]
    verbs: [{who: Mia, action: walk, location: bus stop}]
    follows: [[Leo, Mia]]
  - id: t03-while-dance
    split: test
    scene: dojo
    text: "Yuki dances on the mat while Kenji walks to the weapon rack. Then Kenji slashes twice."
    characters: [Yuki, Kenji]
    verbs: [{who: Yuki, action: [dance-short, dance-long]}, {who: Kenji, action: walk, location: weapon rack}, {who: Kenji, action: slash}]
  - id: t04-meet-library
    split: test
    scene: plaza
    text: "Sam walks to the cafe. Nina runs to the clock tower. Later they meet at the library."
    characters: [Sam, Nina]
    verbs: [{who: Sam, action: walk, location: cafe}, {who: Nina, action: run, location: clock tower}]
    meets: [[Sam, Nina, library]]
  - id: t05-girl-grandfather
    split: test
    scene: park
    text: "The grandfather walks slowly to the bench and sits. The girl runs to the swings. After that she runs to the grandfather and waves."
    characters: [the grandfather, the girl]
    verbs: [{who: the grandfather, action: walk, location: bench}, {who: the girl, action: run, location: playground}, {who: the girl, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
  - id: t06-after-finishes
    split: test
    scene: dojo
    text: "Kenji punches the bag four times. After Kenji finishes, Yuki walks to the shrine and bows."
    characters: [Kenji, Yuki]
    verbs: [{who: Kenji, action: punch}, {who: Yuki, action: walk, location: shrine}, {who: Yuki, action: bow}]
  - id: t07-three-tracks
    split: test
    scene: park
    text: "Anna runs to the gate, Ben walks to the oak tree and Carl walks to the pond. Then Carl waves at Anna."
    characters: [Anna, Ben, Carl]
    verbs: [{who: Anna, action: run, location: gate}, {who: Ben, action: walk, location: oak tree}, {who: Carl, action: walk, location: pond}, {who: Carl, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    faces: [[Carl, Anna]]
  - id: t08-walks-to-her
    split: test
    scene: plaza
    text: "Nina walks to the market stall and waits. Tom walks to her and bows."
    characters: [Nina, Tom]
    verbs: [{who: Nina, action: walk, location: market stall}, {who: Tom, action: bow}]
    faces: [[Tom, Nina]]
  - id: t09-meet-crossing
    split: test
    scene: park
    text: "Ben walks to the kiosk. Anna walks to the playground. Then Anna and Ben meet at the fountain and bow."
    characters: [Ben, Anna]
    verbs: [{who: Ben, action: walk, location: kiosk}, {who: Anna, action: walk, location: playground}, {who: Anna, action: bow}, {who: Ben, action: bow}]
    meets: [[Anna, Ben, fountain]]
  - id: t10-four-plaza
    split: test
    scene: plaza
    text: "Leo walks to the stage. Mia runs to the cafe. Sam walks to the library. Ida walks to the clock tower. Then Ida waves at Leo."
    characters: [Leo, Mia, Sam, Ida]
    verbs: [{who: Leo, action: walk, location: stage}, {who: Mia, action: run, location: cafe}, {who: Sam, action: walk, location: library}, {who: Ida, action: walk, location: clock tower}, {who: Ida, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    faces: [[Ida, Leo]]
  - id: t11-follow-gate
    split: test
    scene: park
    text: "The boy runs to the gate. The mother follows him. Then the boy waves."
    characters: [the boy, the mother]
    verbs: [{who: the boy, action: run, location: gate}, {who: the boy, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    follows: [[the mother, the boy]]
  - id: t12-both-bow
    split: test
    scene: dojo
    text: "Kenji and Yuki walk to the mat. Both bow. Then Yuki walks to the bench while Kenji walks to the punching bag."
    characters: [Kenji, Yuki]
    verbs: [{who: Kenji, action: walk, location: mat}, {who: Yuki, action: walk, location: mat}, {who: Kenji, action: bow}, {who: Yuki, action: bow}, {who: Yuki, action: walk, location: bench}, {who: Kenji, action: walk, location: punching bag}]
  - id: v13-crossing
    split: validation
    scene: park
    text: "Anna walks to the kiosk while Ben walks to the playground. Then Anna runs to the statue and Ben runs to the bench."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: kiosk}, {who: Ben, action: walk, location: playground}, {who: Anna, action: run, location: statue}, {who: Ben, action: run, location: bench}]
  - id: v14-four-same-place
    split: validation
    scene: dojo
    text: "Kenji, Yuki, Aiko and Hiro walk to the mat. Then they bow."
    characters: [Kenji, Yuki, Aiko, Hiro]
    verbs: [{who: Kenji, action: walk, location: mat}, {who: Yuki, action: walk, location: mat}, {who: Aiko, action: walk, location: mat}, {who: Hiro, action: walk, location: mat}, {who: Kenji, action: bow}, {who: Hiro, action: bow}]
  - id: v15-follow-run
    split: validation
    scene: plaza
    text: "The woman runs to the library. The man follows her. Then she waves at him."
    characters: [the woman, the man]
    verbs: [{who: the woman, action: run, location: library}, {who: the woman, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    follows: [[the man, the woman]]
    faces: [[the woman, the man]]
  - id: v16-meet-no-place
    split: validation
    scene: park
    text: "Anna walks to the pond. Ben walks to the kiosk. Then Anna meets Ben. She bows to him."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: pond}, {who: Ben, action: walk, location: kiosk}, {who: Anna, action: bow}]
    faces: [[Anna, Ben]]
  - id: v17-waits-for
    split: validation
    scene: plaza
    text: "Mia walks to the bike rack. Leo waits for her at the stage. Then Leo walks to Mia and waves."
    characters: [Mia, Leo]
    verbs: [{who: Mia, action: walk, location: bike rack}, {who: Leo, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    faces: [[Leo, Mia]]
  - id: v18-back-and-home
    split: validation
    scene: park
    text: "Anna walks to the fountain and Ben walks to the oak tree. Then Anna goes back to where she started while Ben walks to the fountain."
    characters: [Anna, Ben]
    verbs: [{who: Anna, action: walk, location: fountain}, {who: Ben, action: walk, location: oak tree}, {who: Ben, action: walk, location: fountain}]
  - id: v19-three-follow-chain
    split: validation
    scene: plaza
    text: "Leo walks to the cafe. Mia follows Leo. Sam dances at the clock tower for four seconds."
    characters: [Leo, Mia, Sam]
    verbs: [{who: Leo, action: walk, location: cafe}, {who: Sam, action: [dance-short, dance-long], location: clock tower}]
    follows: [[Mia, Leo]]
  - id: v20-timed-while
    split: validation
    scene: dojo
    text: "Yuki kicks three times while Kenji walks to the shrine. After Kenji arrives, Yuki walks to him and bows."
    characters: [Yuki, Kenji]
    verbs: [{who: Yuki, action: kick}, {who: Kenji, action: walk, location: shrine}, {who: Yuki, action: bow}]
    faces: [[Yuki, Kenji]]
  - id: v21-two-friends-they
    split: validation
    scene: park
    text: "The two friends walk to the fountain. Then they wave."
    characters: [the first friend, the second friend]
    verbs: [{who: the first friend, action: walk, location: fountain}, {who: the second friend, action: walk, location: fountain}, {who: the first friend, action: [wave-right-hand, wave-left-hand, wave-both-hands]}, {who: the second friend, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
  - id: v22-three-children
    split: validation
    scene: park
    text: "Three children run to the playground. Then they walk to the pond."
    characters: [the first child, the second child, the third child]
    verbs: [{who: the first child, action: run, location: playground}, {who: the third child, action: run, location: playground}, {who: the first child, action: walk, location: pond}, {who: the second child, action: walk, location: pond}, {who: the third child, action: walk, location: pond}]
  - id: v23-friends-first-second
    split: validation
    scene: park
    text: "Two friends walk to the kiosk. Then the first friend runs to the gate while the second friend waves at her."
    characters: [the first friend, the second friend]
    verbs: [{who: the first friend, action: walk, location: kiosk}, {who: the second friend, action: walk, location: kiosk}, {who: the first friend, action: run, location: gate}, {who: the second friend, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
    faces: [[the second friend, the first friend]]
  - id: v24-one-of-them
    split: validation
    scene: park
    text: "Two friends walk to the kiosk. Then one of them runs to the gate and the other waves."
    characters: [the first friend, the second friend]
    verbs: [{who: the first friend, action: walk, location: kiosk}, {who: the second friend, action: walk, location: kiosk}, {who: the first friend, action: run, location: gate}, {who: the second friend, action: [wave-right-hand, wave-left-hand, wave-both-hands]}]
