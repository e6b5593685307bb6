<?xml version="1.0"?>
<!-- The traditional behavior tree doing the IIBT trees' job without
     inference (the paper's Fig. (a) and its 21-node factory tree): each robot
     takes the nearest goal that no robot before it (by id) claims, walks one
     A* step at a time, waits when a peer stands on or plans its next cell,
     visits its waypoint first, leaves for its charger when the battery is
     low, waits while the team is incomplete, and is done when every robot
     stands on a different goal. Reactive controls re-check every condition
     each tick (a Sequence would resume at its RUNNING MoveToGoal without
     looking at the next cell again). The same tree serves every navigation
     scenario (without a battery or a waypoint those branches never run). -->
<root BTCPP_format="4" main_tree_to_execute="Navigate">
  <BehaviorTree ID="Navigate">
    <ReactiveSequence>
      <Fallback>
        <BatteryEnough/>
        <MoveToCharger/>
      </Fallback>
      <ReactiveFallback>
        <TeamAtGoals/>
        <ReactiveSequence>
          <TeamConnected/>
          <ReactiveFallback>
            <ReactiveSequence>
              <HasWaypoint/>
              <MoveToWaypoint/>
            </ReactiveSequence>
            <ReactiveSequence>
              <SelectGoal goal="{goal}"/>
              <AwayFromGoal goal="{goal}"/>
              <CellFree goal="{goal}"/>
              <NoReservation goal="{goal}"/>
              <MoveToGoal goal="{goal}"/>
            </ReactiveSequence>
          </ReactiveFallback>
        </ReactiveSequence>
        <Wait/>
      </ReactiveFallback>
    </ReactiveSequence>
  </BehaviorTree>
</root>
