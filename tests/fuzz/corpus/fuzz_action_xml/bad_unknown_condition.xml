<?xml version="1.0"?>
<!-- Pick and place, the abstract state machine of thesis Fig. 3.5 (3.2.1),
     unchanged: approach, preshape, grasp, lift and move, put down, release,
     move away. Poses are 4x4 homogeneous transforms, row major, in metres in
     the world frame. The same file runs on every platform (grasp-ml action). -->
<statemachine>
  <object>
    <pose>-1 0 0 0.2 0 0 1 0.7 0 1 0 0.20 0 0 0 1</pose>
    <weight>0.5</weight>
    <shape>cup.mdl</shape>
    <class>cylinder</class>
  </object>

  <state name="approach" type="move">
    <movement>free</movement>
    <hand_shape>open</hand_shape>
    <path>
      <pose>-1 0 0 0.2 0 0 1 0.65 0 1 0 0.25 0 0 0 1</pose>
    </path>
  </state>
  <state name="preshape_hand" type="move">
    <movement>guarded</movement>
    <hand_shape>pinch_grasp_preshape</hand_shape>
  </state>
  <state name="grasp_object" type="grasp">
    <movement>guarded</movement>
    <hand_shape>pinch_grasp</hand_shape>
  </state>
  <state name="lift_object" type="transport">
    <movement>free</movement>
    <hand_shape>pinch_grasp</hand_shape>
    <path>
      <pose>-1 0 0 0.2 0 0 1 0.7 0 1 0 0.25 0 0 0 1</pose>
      <pose>0 0 1 0.7 1 0 0 0.1 0 1 0 0.25 0 0 0 1</pose>
      <pose>1 0 0 0.2 0 0 -1 -0.7 0 1 0 0.35 0 0 0 1</pose>
    </path>
  </state>
  <state name="put_object" type="transport">
    <movement>guarded</movement>
    <hand_shape>pinch_grasp</hand_shape>
    <path>
      <pose>1 0 0 0.2 0 0 -1 -0.8 0 1 0 0.35 0 0 0 1</pose>
    </path>
  </state>
  <state name="release_object" type="release">
    <movement>guarded</movement>
    <hand_shape>open</hand_shape>
  </state>
  <state name="move_from_object" type="move">
    <movement>guarded</movement>
    <hand_shape>open</hand_shape>
    <path>
      <pose>1 0 0 0.2 0 0 -1 -0.60 0 1 0 0.35 0 0 0 1</pose>
    </path>
  </state>
  <state name="success_end" type="success">
  </state>
  <state name="fail_end" type="failure">
  </state>
  <transition origin="approach" destination="preshape_hand">
    <success/>
  </transition>
  <transition origin="preshape_hand" destination="grasp_object">
    <success/>
  </transition>
  <transition origin="grasp_object" destination="lift_object">
    <success/>
    <grasp_stabel/>
  </transition>
  <transition origin="lift_object" destination="fail_end">
    <grasp_lost/>
  </transition>
  <transition origin="lift_object" destination="put_object">
    <success/>
    <grasp_stable/>
  </transition>
  <transition origin="put_object" destination="fail_end">
    <grasp_lost/>
  </transition>
  <transition origin="put_object" destination="release_object">
    <success/>
    <grasp_stable/>
  </transition>
  <transition origin="release_object" destination="move_from_object">
    <success/>
  </transition>
  <transition origin="move_from_object" destination="success_end">
    <success/>
  </transition>
</statemachine>
