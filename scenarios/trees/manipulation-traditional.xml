<?xml version="1.0"?>
<!-- The traditional trees doing the IIBT trees' job (the paper's Fig.
     "r1_bt_compression" and "r2_bt_compression"): every condition and its
     recovery action written out. Each robot runs the tree named by its id.
     The final ReactiveFallback re-checks IsPlaced every tick while waiting. -->
<root BTCPP_format="4">
  <BehaviorTree ID="r1">
    <Sequence>
      <Fallback>
        <IsHolding/>
        <Sequence>
          <Fallback>
            <IsReached at="object"/>
            <MoveTo at="object"/>
          </Fallback>
          <Pick/>
        </Sequence>
      </Fallback>
      <Fallback>
        <IsReached at="meet"/>
        <MoveTo at="meet"/>
      </Fallback>
      <ReactiveFallback>
        <IsPlaced/>
        <ReactiveSequence>
          <PeerReady/>
          <PlaceOnto/>
        </ReactiveSequence>
        <Wait/>
      </ReactiveFallback>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="r2">
    <Sequence>
      <Fallback>
        <IsHolding/>
        <Sequence>
          <Fallback>
            <IsReached at="object"/>
            <MoveTo at="object"/>
          </Fallback>
          <Pick/>
        </Sequence>
      </Fallback>
      <Fallback>
        <IsReached at="meet"/>
        <MoveTo at="meet"/>
      </Fallback>
      <ReactiveFallback>
        <IsPlaced/>
        <Wait/>
      </ReactiveFallback>
    </Sequence>
  </BehaviorTree>
</root>
