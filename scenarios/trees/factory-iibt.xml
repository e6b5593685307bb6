<?xml version="1.0"?>
<!-- Paper section 6.1, the IIBT tree of each robot (5 nodes): while the
     battery is enough, the IIBT node chooses the team's joint policy (goal
     assignment, obstacles, waypoints, simultaneous arrival, pi_stop); when it
     runs low the robot leaves the team for its charger and the others wait
     (their IIBT nodes see one robot fewer connected and execute pi_wait).
     ReactiveSequence re-checks the battery every tick, so a low battery
     halts the IIBT node in the middle of its policy. -->
<root BTCPP_format="4" main_tree_to_execute="Factory">
  <BehaviorTree ID="Factory">
    <ReactiveSequence>
      <Fallback>
        <BatteryEnough/>
        <MoveToCharger/>
      </Fallback>
      <IIBT task="navigate"/>
    </ReactiveSequence>
  </BehaviorTree>
</root>
