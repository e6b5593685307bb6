<?xml version="1.0"?>
<!-- Paper section 6.2, the IIBT trees (Fig. "Interactive inference behavior
     trees"). Each robot runs the tree named by its id.
     r1 (6 nodes): IIBT IsHolding(Bottle) fetches the bottle (moveTo, then
     pick: the paper's pi3 then pi7), a conventional moveTo takes it next to
     Goal C, and IIBT IsPlaced(Bottle, Plate) places it once r2 holds the
     plate there, waiting in s_free until then.
     r2 (3 nodes): IIBT IsHolding(Plate) (pi12 then pi13) and IIBT
     IsMovingWith(Bottle, Plate), which brings the plate to Goal C and holds
     it there until the bottle is on it. -->
<root BTCPP_format="4">
  <BehaviorTree ID="r1">
    <Sequence>
      <IIBT name="IsHolding(Bottle)" task="hold"/>
      <Fallback>
        <IsReached at="meet"/>
        <MoveTo at="meet"/>
      </Fallback>
      <IIBT name="IsPlaced(Bottle,Plate)" task="place"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="r2">
    <Sequence>
      <IIBT name="IsHolding(Plate)" task="hold"/>
      <IIBT name="IsMovingWith(Bottle,Plate)" task="deliver"/>
    </Sequence>
  </BehaviorTree>
</root>
