# @package _global_
# Meta-World's 50 tasks (cowvla/benchmarks/metaworld.py) in LeRobot's four difficulty groups, on
# a Sawyer arm in MuJoCo; data recorded from Meta-World's scripted policies, evaluation in its
# simulator (pip install -e .[metaworld]; make metaworld-deps).
benchmark:
  kind: metaworld
  name: metaworld_mt50
  image_size: 64
  fps: 80                    # Meta-World's control rate (the recorded data's fps is the simulator's own)
  suites: [easy, medium, hard, very_hard]
  tasks:                     # suite -> Meta-World task names; LeRobot's difficulty groups for MT50
    easy: [button-press-v3, button-press-topdown-v3, button-press-topdown-wall-v3, button-press-wall-v3,
           coffee-button-v3, dial-turn-v3, door-close-v3, door-lock-v3, door-open-v3, door-unlock-v3,
           drawer-close-v3, drawer-open-v3, faucet-close-v3, faucet-open-v3, handle-press-v3,
           handle-press-side-v3, handle-pull-v3, handle-pull-side-v3, lever-pull-v3, plate-slide-v3,
           plate-slide-back-v3, plate-slide-back-side-v3, plate-slide-side-v3, reach-v3, reach-wall-v3,
           window-close-v3, window-open-v3, peg-unplug-side-v3]
    medium: [basketball-v3, bin-picking-v3, box-close-v3, coffee-pull-v3, coffee-push-v3, hammer-v3,
             peg-insert-side-v3, push-wall-v3, soccer-v3, sweep-v3, sweep-into-v3]
    hard: [assembly-v3, hand-insert-v3, pick-out-of-hole-v3, pick-place-v3, push-v3, push-back-v3]
    very_hard: [shelf-place-v3, disassemble-v3, stick-pull-v3, stick-push-v3, pick-place-wall-v3]
  task_indices: {easy: null, medium: null, hard: null, very_hard: null}   # suite -> the indices of its tasks to use; null: all
  # One instruction per task. The order is the tasks' global index (the datasets' task ids);
  # tasks in no chosen suite are seen only in the action-free video (play_episodes_per_task).
  instructions:
    assembly-v3: pick up the nut and put it onto the peg
    basketball-v3: pick up the ball and dunk it into the basket
    bin-picking-v3: move the puck from one bin into the other bin
    box-close-v3: pick up the lid and close the box with it
    button-press-topdown-v3: press the button down from above
    button-press-topdown-wall-v3: reach over the wall and press the button down from above
    button-press-v3: press the button in front of the gripper
    button-press-wall-v3: reach around the wall and press the button
    coffee-button-v3: press the button on the coffee machine
    coffee-pull-v3: pull the mug out from under the coffee machine
    coffee-push-v3: push the mug under the coffee machine
    dial-turn-v3: turn the dial half a turn
    disassemble-v3: lift the nut off the peg
    door-close-v3: push the door closed
    door-lock-v3: turn the lock of the door down to lock it
    door-open-v3: pull the door open by its handle
    door-unlock-v3: turn the lock of the door up to unlock it
    hand-insert-v3: put the gripper into the hole in the table
    drawer-close-v3: push the drawer closed
    drawer-open-v3: pull the drawer open
    faucet-open-v3: turn the faucet handle to open the faucet
    faucet-close-v3: turn the faucet handle to close the faucet
    hammer-v3: pick up the hammer and hit the nail into the wall
    handle-press-side-v3: press the handle down from the side
    handle-press-v3: press the handle down
    handle-pull-side-v3: pull the handle up from the side
    handle-pull-v3: pull the handle up
    lever-pull-v3: pull the lever up a quarter turn
    pick-place-wall-v3: pick up the puck, carry it over the wall and put it on the goal
    pick-out-of-hole-v3: pick the puck up out of the hole
    pick-place-v3: pick up the puck and put it on the goal
    plate-slide-v3: slide the plate into the cabinet
    plate-slide-side-v3: slide the plate sideways into the cabinet
    plate-slide-back-v3: slide the plate back out of the cabinet
    plate-slide-back-side-v3: slide the plate sideways out of the cabinet
    peg-insert-side-v3: pick up the peg and insert it sideways into the hole
    peg-unplug-side-v3: pull the peg sideways out of its socket
    soccer-v3: push the ball into the goal
    stick-push-v3: pick up the stick and push the box with it
    stick-pull-v3: pick up the stick and pull the box with it
    push-v3: push the puck to the goal
    push-wall-v3: push the puck around the wall to the goal
    push-back-v3: pull the puck back to the goal
    reach-v3: move the gripper to the goal
    reach-wall-v3: move the gripper over the wall to the goal
    shelf-place-v3: pick up the puck and put it on the shelf
    sweep-into-v3: sweep the puck into the hole
    sweep-v3: sweep the puck off the edge of the table
    window-open-v3: slide the window open
    window-close-v3: slide the window closed
  # Render settings (part of the data stage's key). The fast CPU setting: no shadow map, no
  # multisampling (Meta-World's model: shadowsize 4096, offsamples 4).
  views: [corner4]           # Meta-World cameras, the main one first; corner4 is LeRobot's Meta-World view
  shadows: false
  offsamples: 0
  video_episodes_per_task: 20    # action-free scripted episodes of every chosen task
  play_episodes_per_task: 10     # ... and of every task in the instructions but in no chosen suite
  demos_per_task: 100            # action-labelled scripted demos per task
  action_noise: 0.1              # std of Gaussian noise on the executed actions (labels: the clean expert action); only successes are kept
  generic_videos: 64             # non-robot moving shapes for the extractor's adaptation study
  generic_frames: 32
  seed: 0
eval:                        # Meta-World's 50 fixed initial states per task; LeRobot recommends 10 episodes a task
  suites: ${benchmark.suites}
  episodes_per_task: 50
  batch_size: 50
