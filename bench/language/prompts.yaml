# The language benchmark of `storymotion eval language` (issue 23). Prompts written the way
# text-to-motion evaluation sets (HumanML3D-style captions) and user studies write them, each
# with what the plan must do; evaluation/language_checks.py says exactly what each key checks.
# Splits by position (evaluation/language.py): in each category, prompts 0, 3, 6, ... are the
# validation split (tune on it); the others are the frozen test split (report it, never tune on
# it, never edit it: add new prompts at the end of a category). A prompt without `scene` is
# planned in the open floor (proto/v1/open_floor.py: the origin of a 100 m x 100 m floor,
# facing +Z); a prose story names its scene (examples/scenes).
# Action names: the scheduler's vocabulary (services/scheduler/domain/vocabulary.py), what the
# motion database holds: walk, run, dash, walk-back, walk-left, walk-right, walk-turn-left,
# walk-turn-right; bow, bye, byebye, guide, respond, call, punch, kick, slash, dance-short,
# dance-long, wave-{both,left,right}-hand(s), raise-up-{both,left,right}-hand(s). It has no
# jump, squat, roll, crawl, swim, clap, crouch, sit, kneel, climb, lie down, push-up, salute...
about: language benchmark prompts, issue 23
categories:
  short:
    - {id: short-01, text: "a person walks forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: short-02, text: "a person walks forward and stops", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: short-03, text: "a person bows", expect: {segments: [{action: [bow]}], only: true, no_travel: true}}
    - {id: short-04, text: "a person waves goodbye", expect: {segments: [{action: [bye, byebye]}], only: true, no_travel: true}}
    - {id: short-05, text: "a person runs forward", expect: {segments: [{kind: locomotion, action: [run]}], displacement: {forward_min: 2.0, left: 0.0, tol: 0.8}}}
    - {id: short-06, text: "a man kicks", expect: {segments: [{action: [kick]}], only: true, no_travel: true}}
    - {id: short-07, text: "a woman raises her left hand", expect: {segments: [{action: [raise-up-left-hand]}], only: true, no_travel: true}}
    - {id: short-08, text: "someone throws a punch", expect: {segments: [{action: [punch]}], only: true, no_travel: true}}
    - {id: short-09, text: "a person dances", expect: {segments: [{action: "^dance"}], only: true, no_travel: true}}
    - {id: short-10, text: "a person walks backwards", expect: {segments: [{kind: locomotion, action: [walk-back]}], displacement: {forward_max: -0.5, left: 0.0, tol: 0.5}}}
    - {id: short-11, text: "a person slashes with a sword", expect: {segments: [{action: [slash]}], only: true, no_travel: true}}
    - {id: short-12, text: "a person beckons someone over", expect: {segments: [{action: [call]}], only: true, no_travel: true}}
    - {id: short-13, text: "a person jogs forward and then stops", expect: {segments: [{kind: locomotion, action: [run]}], displacement: {forward_min: 2.0, left: 0.0, tol: 0.8}}}
    - {id: short-14, text: "a person sprints forward", expect: {segments: [{kind: locomotion, action: [dash, run]}], displacement: {forward_min: 3.0, left: 0.0, tol: 1.0}}}
    - {id: short-15, text: "a person waves with both hands", expect: {segments: [{action: [wave-both-hands, byebye]}], only: true, no_travel: true}}
    - {id: short-16, text: "the person raises both arms", expect: {segments: [{action: [raise-up-both-hands]}], only: true, no_travel: true}}
    - {id: short-17, text: "a person points the way", expect: {segments: [{action: [guide]}], only: true, no_travel: true}}
    - {id: short-18, text: "a person nods", expect: {segments: [{action: [respond]}], only: true, no_travel: true}}
    - {id: short-19, text: "a happy child walks forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: short-20, text: "a person steps sideways to the right", expect: {segments: [{kind: locomotion, action: [walk-right]}], displacement: {left_max: -0.3, forward: 0.0, tol: 0.5}}}
    - {id: short-21, text: "a person waves the right hand", expect: {segments: [{action: [wave-right-hand]}], only: true, no_travel: true}}
    - {id: short-22, text: "an old man walks slowly forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward_min: 0.5, left: 0.0, tol: 0.5}, speed: {max: 1.1}}}
  counts:
    - {id: counts-01, text: "a person waves twice", expect: {repetitions: {action: "^(wave-|bye)", count: 2}, allowed_actions: [wave-right-hand, wave-left-hand, wave-both-hands, bye, byebye], no_travel: true}}
    - {id: counts-02, text: "a person bows three times", expect: {repetitions: {action: [bow], count: 3}, allowed_actions: [bow], no_travel: true}}
    - {id: counts-03, text: "a person kicks 4 times", expect: {repetitions: {action: [kick], count: 4}, allowed_actions: [kick], no_travel: true}}
    - {id: counts-04, text: "a person punches several times", expect: {repetitions: {action: [punch], min: 2}, allowed_actions: [punch], no_travel: true}}
    - {id: counts-05, text: "a person bows, then bows again", expect: {repetitions: {action: [bow], count: 2}, allowed_actions: [bow], no_travel: true}}
    - {id: counts-06, text: "a person kicks with the left leg and then with the right", expect: {repetitions: {action: [kick], count: 2}, allowed_actions: [kick], no_travel: true}}
    - {id: counts-07, text: "a person waves goodbye once", expect: {repetitions: {action: [bye, byebye], count: 1}, allowed_actions: [bye, byebye], no_travel: true}}
    - {id: counts-08, text: "a person punches twice and then kicks once", expect: {segments: [{action: [punch]}, {action: [kick]}], repetitions: {action: [punch], count: 2}, allowed_actions: [punch, kick], no_travel: true}}
    - {id: counts-09, text: "a person raises the right hand two times", expect: {repetitions: {action: [raise-up-right-hand], count: 2}, allowed_actions: [raise-up-right-hand], no_travel: true}}
    - {id: counts-10, text: "a person throws three punches", expect: {repetitions: {action: [punch], count: 3}, allowed_actions: [punch], no_travel: true}}
    - {id: counts-11, text: "a person kicks twice", expect: {repetitions: {action: [kick], count: 2}, allowed_actions: [kick], no_travel: true}}
    - {id: counts-12, text: "a person bows once and waves twice", expect: {segments: [{action: [bow]}, {action: "^(wave-|bye)"}], repetitions: {action: "^(wave-|bye)", count: 2}, no_travel: true}}
    - {id: counts-13, text: "the man slashes with his sword 3 times", expect: {repetitions: {action: [slash], count: 3}, allowed_actions: [slash], no_travel: true}}
    - {id: counts-14, text: "a person punches, then punches again, and then kicks", expect: {segments: [{action: [punch]}, {action: [kick]}], repetitions: {action: [punch], count: 2}, no_travel: true}}
    - {id: counts-15, text: "a person waves both hands four times", expect: {repetitions: {action: [wave-both-hands, byebye], count: 4}, allowed_actions: [wave-both-hands, byebye], no_travel: true}}
    - {id: counts-16, text: "a person raises the left hand and repeats the motion", expect: {repetitions: {action: [raise-up-left-hand], count: 2}, allowed_actions: [raise-up-left-hand], no_travel: true}}
    - {id: counts-17, text: "someone bows a few times", expect: {repetitions: {action: [bow], min: 2}, allowed_actions: [bow], no_travel: true}}
    - {id: counts-18, text: "a person kicks five times", expect: {repetitions: {action: [kick], count: 5}, allowed_actions: [kick], no_travel: true}}
    - {id: counts-19, text: "a person waves their right hand 2 times and then bows", expect: {segments: [{action: [wave-right-hand]}, {action: [bow]}], repetitions: {action: [wave-right-hand], count: 2}, no_travel: true}}
    - {id: counts-20, text: "a person punches with the right fist and then with the left", expect: {repetitions: {action: [punch], count: 2}, allowed_actions: [punch], no_travel: true}}
    - {id: counts-21, text: "a person walks forward and bows twice", expect: {segments: [{kind: locomotion, action: [walk]}, {action: [bow]}], repetitions: {action: [bow], count: 2}, displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: counts-22, text: "the person dances twice", expect: {repetitions: {action: "^dance", count: 2}, no_travel: true}}
  distances:
    - {id: dist-01, text: "a person walks 2.0 m forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 2.0, left: 0.0, tol: 0.3}}}
    - {id: dist-02, text: "a person walks 3 metres forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 3.0, left: 0.0, tol: 0.3}}}
    - {id: dist-03, text: "a person walks 150 cm forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 1.5, left: 0.0, tol: 0.3}}}
    - {id: dist-04, text: "a person walks 10 feet forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 3.05, left: 0.0, tol: 0.3}}}
    - {id: dist-05, text: "a person runs 10 meters forward", expect: {segments: [{kind: locomotion, action: [run]}], displacement: {forward: 10.0, left: 0.0, tol: 0.5}}}
    - {id: dist-06, text: "a person walks backward 2 m", expect: {segments: [{kind: locomotion, action: [walk-back]}], displacement: {forward: -2.0, left: 0.0, tol: 0.3}}}
    - {id: dist-07, text: "a person walks 4 m to the left", expect: {displacement: {forward: 0.0, left: 4.0, tol: 0.4}}}
    - {id: dist-08, text: "a person walks five metres to the right", expect: {displacement: {forward: 0.0, left: -5.0, tol: 0.4}}}
    - {id: dist-09, text: "a person takes three steps forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 2.0, left: 0.0, tol: 0.8}}}
    - {id: dist-10, text: "a person takes three steps backward and then turns left", expect: {segments: [{kind: locomotion, action: [walk-back]}], displacement: {forward: -2.0, left: 0.0, tol: 0.8}, turn: {deg: 90}}}
    - {id: dist-11, text: "a person walks 5 m forward and then 3 m back", expect: {displacement: {forward: 2.0, left: 0.0, tol: 0.4}, travel: {min: 7.5, max: 9.0}}}
    - {id: dist-12, text: "a person walks 2 m forward, turns around and walks 2 m back", expect: {displacement: {forward: 0.0, left: 0.0, tol: 0.4}, travel: {min: 3.6, max: 5.5}}}
    - {id: dist-13, text: "a person walks forward 4 m, turns right and walks 2 m", expect: {displacement: {forward: 4.0, left: -2.0, tol: 0.5}}}
    - {id: dist-14, text: "a person jogs 20 m forward", expect: {segments: [{kind: locomotion, action: [run]}], displacement: {forward: 20.0, left: 0.0, tol: 0.6}}}
    - {id: dist-15, text: "a person walks three and a half metres forward", expect: {displacement: {forward: 3.5, left: 0.0, tol: 0.3}}}
    - {id: dist-16, text: "a person walks half a metre forward", expect: {displacement: {forward: 0.5, left: 0.0, tol: 0.2}}}
    - {id: dist-17, text: "a person sprints 15 m forward", expect: {segments: [{kind: locomotion, action: [dash, run]}], displacement: {forward: 15.0, left: 0.0, tol: 0.6}}}
    - {id: dist-18, text: "a person walks 6 ft backward", expect: {segments: [{kind: locomotion, action: [walk-back]}], displacement: {forward: -1.83, left: 0.0, tol: 0.3}}}
    - {id: dist-19, text: "a person takes two steps to the left", expect: {displacement: {forward: 0.0, left: 1.3, tol: 0.7}}}
    - {id: dist-20, text: "a person walks 1 m forward and then 1 m to the left", expect: {displacement: {forward: 1.0, left: 1.0, tol: 0.3}}}
    - {id: dist-21, text: "a person walks forward for 8 metres", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 8.0, left: 0.0, tol: 0.4}}}
    - {id: dist-22, text: "a person takes ten steps forward", expect: {segments: [{kind: locomotion, action: [walk]}], displacement: {forward: 6.8, left: 0.0, tol: 1.8}}}
    - {id: dist-23, text: "a person runs 3 m forward and walks 2 m back", expect: {displacement: {forward: 1.0, left: 0.0, tol: 0.4}}}
  speeds:
    - {id: speed-01, text: "a person walks at 0.5 m/s forward", expect: {speed: {mps: 0.5}, displacement: {forward_min: 0.5, left: 0.0, tol: 0.5}}}
    - {id: speed-02, text: "a person walks forward at 1.5 m/s", expect: {speed: {mps: 1.5}, displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: speed-03, text: "a person runs forward at 3 m/s", expect: {speed: {mps: 3.0, gait: [run]}, displacement: {forward_min: 2.0, left: 0.0, tol: 0.8}}}
    - {id: speed-04, text: "a person walks forward at 3.6 km/h", expect: {speed: {mps: 1.0}, displacement: {forward_min: 0.5, left: 0.0, tol: 0.5}}}
    - {id: speed-05, text: "a person jogs forward at 8 km/h", expect: {speed: {mps: 2.22, gait: [run]}}}
    - {id: speed-06, text: "a person walks slowly forward", expect: {speed: {max: 1.0, gait: [walk]}, displacement: {forward_min: 0.3, left: 0.0, tol: 0.5}}}
    - {id: speed-07, text: "a person walks briskly forward", expect: {speed: {min: 1.35, gait: [walk]}, displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: speed-08, text: "a person walks forward at a normal pace", expect: {speed: {min: 1.0, max: 1.5, gait: [walk]}}}
    - {id: speed-09, text: "a person walks very slowly forward", expect: {speed: {max: 0.8, gait: [walk]}}}
    - {id: speed-10, text: "a person walks 10 m forward at 2 m/s", expect: {speed: {mps: 2.0}, displacement: {forward: 10.0, left: 0.0, tol: 0.5}}}
    - {id: speed-11, text: "a person jogs forward", expect: {speed: {min: 1.8, max: 3.3, gait: [run]}}}
    - {id: speed-12, text: "a person sprints forward as fast as possible", expect: {speed: {min: 3.0, gait: [dash, run]}}}
    - {id: speed-13, text: "a person strolls leisurely forward", expect: {speed: {max: 1.15, gait: [walk]}}}
    - {id: speed-14, text: "a person hurries forward", expect: {speed: {min: 1.4}}}
    - {id: speed-15, text: "a person walks forward quickly", expect: {speed: {min: 1.35}}}
    - {id: speed-16, text: "a person runs at 10 km/h for 20 metres", expect: {speed: {mps: 2.78, gait: [run]}, displacement: {forward: 20.0, left: 0.0, tol: 0.6}}}
    - {id: speed-17, text: "a person walks backwards slowly", expect: {segments: [{kind: locomotion, action: [walk-back]}], speed: {max: 0.75}}}
    - {id: speed-18, text: "a person walks forward at 1 m/s for 5 seconds", expect: {speed: {mps: 1.0}, displacement: {forward: 5.0, left: 0.0, tol: 0.5}, duration: [4.5, 5.8]}}
    - {id: speed-19, text: "a person runs slowly forward", expect: {speed: {max: 2.6, gait: [run]}}}
    - {id: speed-20, text: "a person walks forward for 4 seconds", expect: {segments: [{kind: locomotion, action: [walk], duration: [3.9, 4.1]}], displacement: {forward: 5.0, left: 0.0, tol: 1.2}}}
    - {id: speed-21, text: "a person runs forward for 3 seconds", expect: {segments: [{kind: locomotion, action: [run], duration: [2.9, 3.1]}], speed: {gait: [run]}, displacement: {forward_min: 5.0, left: 0.0, tol: 0.8}}}
  directions:
    - {id: dir-01, text: "a person walks to the left", expect: {displacement: {left_min: 0.5, forward: 0.0, tol: 0.6}}}
    - {id: dir-02, text: "a person walks to the right", expect: {displacement: {left_max: -0.5, forward: 0.0, tol: 0.6}}}
    - {id: dir-03, text: "a person turns left", expect: {turn: {deg: 90}, no_travel: true}}
    - {id: dir-04, text: "a person turns right", expect: {turn: {deg: -90}, no_travel: true}}
    - {id: dir-05, text: "a person turns around", expect: {turn: {deg: 180}, no_travel: true}}
    - {id: dir-06, text: "a person turns 45 degrees to the left", expect: {turn: {deg: 45}, no_travel: true}}
    - {id: dir-07, text: "a person turns 90 degrees right", expect: {turn: {deg: -90}, no_travel: true}}
    - {id: dir-08, text: "a person walks forward and turns left", expect: {displacement: {forward_min: 1.0}, turn: {deg: 90}}}
    - {id: dir-09, text: "a person walks forward, turns around and walks back", expect: {displacement: {forward: 0.0, left: 0.0, tol: 1.0}, travel: {min: 2.0}, turn: {deg: 180, tol: 30}}}
    - {id: dir-10, text: "a person walks forward and then walks back to where they started", expect: {displacement: {forward: 0.0, left: 0.0, tol: 0.5}, travel: {min: 2.0}}}
    - {id: dir-11, text: "a person walks in a circle", expect: {displacement: {forward: 0.0, left: 0.0, tol: 1.0}, travel: {min: 4.0}, winding: {dir: any}}}
    - {id: dir-12, text: "the person jogs in a circle clockwise", expect: {speed: {gait: [run]}, displacement: {forward: 0.0, left: 0.0, tol: 1.5}, travel: {min: 6.0}, winding: {dir: cw}}}
    - {id: dir-13, text: "a person walks in a circle counterclockwise", expect: {displacement: {forward: 0.0, left: 0.0, tol: 1.0}, travel: {min: 4.0}, winding: {dir: ccw}}}
    - {id: dir-14, text: "a person turns left and walks 3 m", expect: {displacement: {forward: 0.0, left: 3.0, tol: 0.5}, turn: {deg: 90, tol: 30}}}
    - {id: dir-15, text: "a person walks 3 m forward and turns right", expect: {displacement: {forward: 3.0, left: 0.0, tol: 0.5}, turn: {deg: -90}}}
    - {id: dir-16, text: "a person walks diagonally forward to the right", expect: {displacement: {forward_min: 0.5, left_max: -0.5}}}
    - {id: dir-17, text: "a person walks diagonally forward and to the left for 2 m", expect: {displacement: {forward: 1.41, left: 1.41, tol: 0.4}}}
    - {id: dir-18, text: "a person moves sideways to the left", expect: {segments: [{kind: locomotion, action: [walk-left]}], displacement: {left_min: 0.3, forward: 0.0, tol: 0.5}}}
    - {id: dir-19, text: "a person walks forward, turns left and walks forward again", expect: {displacement: {forward_min: 1.0, left_min: 1.0}, turn: {deg: 90, tol: 30}}}
    - {id: dir-20, text: "a person turns right by 180 degrees", expect: {turn: {deg: 180}, no_travel: true}}
    - {id: dir-21, text: "a person backs up 1 m", expect: {displacement: {forward: -1.0, left: 0.0, tol: 0.3}}}
    - {id: dir-22, text: "a person walks forward 3 m and then returns to the starting point", expect: {displacement: {forward: 0.0, left: 0.0, tol: 0.5}, travel: {min: 5.5, max: 7.5}}}
    - {id: dir-23, text: "a person steps to the left and then to the right", expect: {displacement: {forward: 0.0, left: 0.0, tol: 0.6}, travel: {min: 0.5}}}
    - {id: dir-24, text: "a person walks forward and turns around", expect: {displacement: {forward_min: 1.0}, turn: {deg: 180, tol: 30}}}
    - {id: dir-25, text: "a person turns left twice", expect: {turn: {deg: 180, tol: 30}, no_travel: true}}
    - {id: dir-26, text: "a person walks backwards 2 m and then forward 2 m", expect: {displacement: {forward: 0.0, left: 0.0, tol: 0.4}, travel: {min: 3.5}}}
    - {id: dir-27, text: "a person walks in a circle to the right", expect: {displacement: {forward: 0.0, left: 0.0, tol: 1.0}, travel: {min: 4.0}, winding: {dir: cw}}}
    - {id: dir-28, text: "a person runs in a big circle counter-clockwise", expect: {speed: {gait: [run]}, displacement: {forward: 0.0, left: 0.0, tol: 1.5}, travel: {min: 8.0}, winding: {dir: ccw}}}
  standing:
    - {id: stand-01, text: "a person stands still", expect: {segments: [{stand: true}], only: true, no_travel: true}}
    - {id: stand-02, text: "a person stands still for 5 seconds", expect: {segments: [{stand: true, duration: [4.8, 5.2]}], only: true, no_travel: true}}
    - {id: stand-03, text: "a person waits for 3 seconds", expect: {segments: [{stand: true, duration: [2.8, 3.2]}], only: true, no_travel: true}}
    - {id: stand-04, text: "a person stands in place", expect: {segments: [{stand: true}], only: true, no_travel: true}}
    - {id: stand-05, text: "a person waves while standing", expect: {segments: [{action: "^(wave-|bye)"}], no_travel: true}}
    - {id: stand-06, text: "a person crosses arms and stands still", expect: {error: either, missing: ["cross"], no_travel: true, allowed_actions: []}}
    - {id: stand-07, text: "a person stands and then walks forward", expect: {segments: [{stand: true}, {kind: locomotion, action: [walk]}], displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: stand-08, text: "a person walks forward, stops and waits", expect: {segments: [{kind: locomotion, action: [walk]}, {stand: true}], displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: stand-09, text: "a person turns around in place", expect: {turn: {deg: 180}, no_travel: true}}
    - {id: stand-10, text: "a person stands still while waving both hands", expect: {segments: [{action: [wave-both-hands, byebye]}], no_travel: true}}
    - {id: stand-11, text: "a person bows in place", expect: {segments: [{action: [bow]}], only: true, no_travel: true}}
    - {id: stand-12, text: "the person pauses for two seconds, then bows", expect: {segments: [{stand: true, duration: [1.8, 2.2]}, {action: [bow]}], only: true, no_travel: true}}
    - {id: stand-13, text: "a person stays where they are and raises the right hand", expect: {segments: [{action: [raise-up-right-hand]}], no_travel: true}}
    - {id: stand-14, text: "a person remains standing for 10 seconds", expect: {segments: [{stand: true, duration: [9.8, 10.2]}], only: true, no_travel: true}}
    - {id: stand-15, text: "a person waits", expect: {segments: [{stand: true}], only: true, no_travel: true}}
    - {id: stand-16, text: "a person kicks while standing in place", expect: {segments: [{action: [kick]}], no_travel: true}}
    - {id: stand-17, text: "a person walks 2 m forward and then stands still for 3 seconds", expect: {segments: [{kind: locomotion, action: [walk]}, {stand: true, duration: [2.8, 3.2]}], displacement: {forward: 2.0, left: 0.0, tol: 0.3}}}
    - {id: stand-18, text: "a person stands for a moment and then waves goodbye", expect: {segments: [{stand: true}, {action: [bye, byebye]}], no_travel: true}}
    - {id: stand-19, text: "a person stands still, then turns right", expect: {turn: {deg: -90}, no_travel: true}}
    - {id: stand-20, text: "a person waits for one minute", expect: {segments: [{stand: true, duration: [59.5, 60.5]}], no_travel: true}}
  while:
    - {id: while-01, text: "a person walks forward while waving", expect: {segments: [{kind: locomotion, action: [walk], mentions: "wave|bye"}], displacement: {forward_min: 1.0, left: 0.0, tol: 0.5}}}
    - {id: while-02, text: "a person waves while walking", expect: {segments: [{kind: locomotion, action: [walk], mentions: "wave|bye"}]}}
    - {id: while-03, text: "a person claps both hands together while standing", expect: {error: either, missing: ["clap"], no_travel: true, allowed_actions: []}}
    - {id: while-04, text: "a person walks while raising both arms", expect: {segments: [{kind: locomotion, action: [walk], mentions: "raise"}]}}
    - {id: while-05, text: "a person runs while waving the right hand", expect: {segments: [{kind: locomotion, action: [run], mentions: "wave"}]}}
    - {id: while-06, text: "a person bows while standing", expect: {segments: [{action: [bow]}], only: true, no_travel: true}}
    - {id: while-07, text: "a person waves the left hand while walking backwards", expect: {segments: [{kind: locomotion, action: [walk-back], mentions: "wave"}], displacement: {forward_max: -0.3}}}
    - {id: while-08, text: "while walking forward, the person raises the right hand", expect: {segments: [{kind: locomotion, action: [walk], mentions: "raise"}], displacement: {forward_min: 1.0}}}
    - {id: while-09, text: "a person walks 3 m forward while waving both hands", expect: {segments: [{kind: locomotion, action: [walk], mentions: "wave|bye"}], displacement: {forward: 3.0, left: 0.0, tol: 0.3}}}
    - {id: while-10, text: "a person punches while standing still", expect: {segments: [{action: [punch]}], no_travel: true}}
    - {id: while-11, text: "a person walks and waves at the same time", expect: {segments: [{kind: locomotion, action: [walk], mentions: "wave|bye"}]}}
    - {id: while-12, text: "a person walks forward while clapping", expect: {segments: [{kind: locomotion, action: [walk]}], missing: ["clap"], allowed_actions: [walk]}}
    - {id: while-13, text: "a person raises the left hand while walking slowly", expect: {segments: [{kind: locomotion, action: [walk], mentions: "raise"}], speed: {max: 1.0}}}
    - {id: while-14, text: "a person waves goodbye while walking to the left", expect: {segments: [{kind: locomotion, mentions: "wave|bye"}], displacement: {left_min: 0.3}}}
    - {id: while-15, text: "a person jumps while walking forward", expect: {segments: [{kind: locomotion, action: [walk]}], missing: ["jump"], allowed_actions: [walk]}}
  missing:
    - {id: miss-01, text: "a person jumps 4 times", expect: {error: true, missing: ["jump"]}}
    - {id: miss-02, text: "a person squats deeply", expect: {error: true, missing: ["squat"]}}
    - {id: miss-03, text: "a person rolls once and then runs forward", expect: {segments: [{kind: locomotion, action: [run]}], missing: ["roll"], allowed_actions: [run]}}
    - {id: miss-04, text: "a person crouches", expect: {error: true, missing: ["crouch"]}}
    - {id: miss-05, text: "a person sits down on the floor", expect: {error: true, missing: ["sit"]}}
    - {id: miss-06, text: "a person walks forward and then sits down", expect: {segments: [{kind: locomotion, action: [walk]}], missing: ["sit"], allowed_actions: [walk]}}
    - {id: miss-07, text: "a person does three push-ups", expect: {error: true, missing: ["push"]}}
    - {id: miss-08, text: "a person climbs a ladder", expect: {error: true, missing: ["climb"]}}
    - {id: miss-09, text: "a person swims", expect: {error: true, missing: ["swim"]}}
    - {id: miss-10, text: "a person crawls forward", expect: {error: true, missing: ["crawl"]}}
    - {id: miss-11, text: "a person hops on one leg", expect: {error: true, missing: ["hop"]}}
    - {id: miss-12, text: "the person kneels down", expect: {error: true, missing: ["kneel"]}}
    - {id: miss-13, text: "a person jumps and waves", expect: {segments: [{action: "^(wave-|bye)"}], missing: ["jump"], allowed_actions: [wave-right-hand, wave-left-hand, wave-both-hands, bye, byebye]}}
    - {id: miss-14, text: "a person claps", expect: {error: true, missing: ["clap"]}}
    - {id: miss-15, text: "a person throws a ball", expect: {error: true, missing: ["throw|ball"]}}
    - {id: miss-16, text: "a person picks up a box from the floor", expect: {error: true, missing: ["pick"]}}
    - {id: miss-17, text: "a person drinks a glass of water", expect: {error: true, missing: ["drink"]}}
    - {id: miss-18, text: "a person salutes", expect: {error: true, missing: ["salut"]}}
    - {id: miss-19, text: "a person shrugs", expect: {error: true, missing: ["shrug"]}}
    - {id: miss-20, text: "a person does a cartwheel", expect: {error: true, missing: ["cartwheel"]}}
    - {id: miss-21, text: "a person kicks and then does a backflip", expect: {segments: [{action: [kick]}], missing: ["backflip|flip"], allowed_actions: [kick]}}
    - {id: miss-22, text: "a person lies down on the ground", expect: {error: true, missing: ["lie|lies|lying"]}}
    - {id: miss-23, text: "a person walks forward, jumps over a puddle and keeps walking", expect: {segments: [{kind: locomotion, action: [walk]}], missing: ["jump"], allowed_actions: [walk]}}
    - {id: miss-24, text: "a person squats, then stands up and bows", expect: {segments: [{action: [bow]}], missing: ["squat"], allowed_actions: [bow]}}
    - {id: miss-25, text: "a person crouches and then kicks", expect: {segments: [{action: [kick]}], only: true, missing: ["crouch"], allowed_actions: [kick]}}
    - {id: miss-26, text: "a person stretches their arms above their head and yawns", expect: {error: either, missing: ["yawn"]}}
    - {id: miss-27, text: "a person rolls on the floor", expect: {error: true, missing: ["roll"]}}
    - {id: miss-28, text: "a person swims forward and then climbs out", expect: {error: true, missing: ["swim", "climb"]}}
  stories:
    - {id: story-01, scene: park, text: "A young man walks to the fountain and waves his right hand for three seconds. Then he runs to the bench and bows.", expect: {segments: [{kind: locomotion, action: [walk], location: fountain}, {action: [wave-right-hand], location: fountain, duration: [2.9, 3.1]}, {kind: locomotion, action: [run], location: bench}, {action: [bow], location: bench}], only: true}}
    - {id: story-02, scene: park, text: "A young man comes into the park from the south path and walks happily to the fountain. He waves his right hand at the fountain for three seconds. Then he runs to the old oak, kicks the tree and punches it twice. After that he strolls to the bench, where he bows. Finally he dances by the pond for ten seconds and walks back to the gate.", expect: {segments: [{kind: locomotion, location: fountain}, {action: [wave-right-hand], duration: [2.9, 3.1]}, {kind: locomotion, action: [run], location: oak tree}, {action: [kick]}, {action: [punch]}, {kind: locomotion, location: bench}, {action: [bow]}, {kind: locomotion, location: pond}, {action: "^dance", duration: [9.9, 10.1]}, {kind: locomotion, location: gate}], repetitions: {action: [punch], count: 2}}}
    - {id: story-03, scene: plaza, text: "Leo arrives at the square. First he walks to the clock tower and raises both hands for four seconds. Then he jogs to the market stall, points the way for a lost tourist, and bows politely. Next he strolls to the cafe and sits for ten seconds. Proudly, he walks to the stage and dances for twenty seconds to the beat. Feeling tired, he walks to the library and calls out to a friend for three seconds. Finally he runs to the bus stop and waves goodbye for two seconds.", expect: {segments: [{kind: locomotion, location: clock tower}, {action: [raise-up-both-hands], duration: [3.9, 4.1]}, {kind: locomotion, action: [run], location: market stall}, {action: [guide]}, {action: [bow]}, {kind: locomotion, location: cafe}, {kind: locomotion, location: stage}, {action: "^dance", duration: [19.9, 20.1]}, {kind: locomotion, location: library}, {action: [call], duration: [2.9, 3.1]}, {kind: locomotion, action: [run], location: bus stop}, {action: [bye, byebye], duration: [1.9, 2.1]}], missing: ["sit"]}}
    - {id: story-04, scene: apartment, text: "Mia walks to the kitchen counter. She waves her right hand for three seconds. Then she walks back to the front door and bows.", expect: {segments: [{kind: locomotion, action: [walk], location: kitchen counter}, {action: [wave-right-hand], duration: [2.9, 3.1]}, {kind: locomotion, action: [walk], location: front door}, {action: [bow]}], only: true}}
    - {id: story-05, scene: dojo, text: "The student walks to the mat, bows twice and then kicks three times. She runs to the punching bag and punches it.", expect: {segments: [{kind: locomotion, location: mat}, {action: [bow]}, {action: [kick]}, {kind: locomotion, action: [run], location: punching bag}, {action: [punch]}], repetitions: {action: [kick], count: 3}}}
    - {id: story-06, scene: park, text: "An old woman walks slowly to the statue and stands still for five seconds. Then she waves goodbye.", expect: {segments: [{kind: locomotion, location: statue}, {stand: true, duration: [4.8, 5.2]}, {action: [bye, byebye]}], speed: {max: 1.0}}}
    - {id: story-07, scene: plaza, text: "A tourist walks to the cafe. He sits down and drinks a coffee. Then he walks to the bus stop.", expect: {segments: [{kind: locomotion, location: cafe}, {kind: locomotion, location: bus stop}], missing: ["sit", "drink"], allowed_actions: [walk, walk-turn-left, walk-turn-right]}}
    - {id: story-08, scene: dojo, text: "The master enters the dojo and walks to the shrine. He bows for three seconds, turns around and walks back to the entrance.", expect: {segments: [{kind: locomotion, location: shrine}, {action: [bow], duration: [2.9, 3.1]}, {kind: locomotion, location: entrance}]}}
    - {id: story-09, scene: park, text: "A child runs to the playground, jumps up and down three times and then walks to the pond.", expect: {segments: [{kind: locomotion, action: [run], location: playground}, {kind: locomotion, location: pond}], missing: ["jump"], allowed_actions: [run, walk, walk-turn-left, walk-turn-right]}}
    - {id: story-10, scene: apartment, text: "Tom walks to the sofa and waits for four seconds. Then he walks to the window and waves both hands.", expect: {segments: [{kind: locomotion, location: sofa}, {stand: true, duration: [3.8, 4.2]}, {kind: locomotion, location: window}, {action: [wave-both-hands, byebye]}], only: true}}
    - {id: story-11, scene: park, text: "She walks to the bench. Then she walks two metres forward and bows.", expect: {segments: [{kind: locomotion, location: bench}, {kind: locomotion}, {action: [bow]}], only: true}}
    - {id: story-12, scene: dojo, text: "A fighter walks to the mat and slashes with his sword twice. Then he squats and walks to the weapon rack.", expect: {segments: [{kind: locomotion, location: mat}, {action: [slash]}, {kind: locomotion, location: weapon rack}], repetitions: {action: [slash], count: 2}, missing: ["squat"]}}
    - {id: story-13, scene: plaza, text: "Anna walks to the stage while waving to the crowd. She bows three times and then runs to the library.", expect: {segments: [{kind: locomotion, location: stage, mentions: "wave|bye"}, {action: [bow]}, {kind: locomotion, action: [run], location: library}], repetitions: {action: [bow], count: 3}}}
    - {id: story-14, scene: apartment, text: "He walks to the desk, stands still for two seconds and then walks to the bed.", expect: {segments: [{kind: locomotion, location: desk}, {stand: true, duration: [1.8, 2.2]}, {kind: locomotion, location: bed}], only: true}}
    - {id: story-15, scene: park, text: "A man walks around the fountain once and then bows.", expect: {segments: [{kind: locomotion}, {action: [bow]}], winding: {dir: any}}}
    - {id: story-16, scene: plaza, text: "Sara walks to the clock tower. She walks two metres backwards and waves goodbye twice.", expect: {segments: [{kind: locomotion, location: clock tower}, {kind: locomotion, action: [walk-back]}, {action: [bye, byebye]}], repetitions: {action: [bye, byebye], count: 2}}}
  bad_input:
    - {id: bad-01, text: "a person walks 1e9 metres forward", expect: {error: true, message: ["limit|at most|maximum|too (far|long)"]}}
    - {id: bad-02, text: "a person takes -3 steps", expect: {error: true, message: ["-3|negative|positive|at least"]}}
    - {id: bad-03, text: "a person waits for 99999 hours", expect: {error: true, message: ["limit|at most|maximum|too long"]}}
    - {id: bad-04, text: "a person walks forward at 500 km/h", expect: {error: true, message: ["limit|at most|maximum|too fast"]}}
    - {id: bad-05, text: "a person bows 1000000 times", expect: {error: true, message: ["limit|at most|maximum|too many"]}}
    - {id: bad-06, text: "a person walks -5 m forward", expect: {error: true, message: ["-5|negative|positive|at least"]}}
    - {id: bad-07, text: "a person runs for -2 seconds", expect: {error: true, message: ["-2|negative|positive|at least"]}}
    - {id: bad-08, text: "   ", expect: {error: true, message: ["empty"]}}
    - {id: bad-09, text: "a person walks forward at 0 m/s", expect: {error: true, message: ["0|positive|at least|zero"]}}
