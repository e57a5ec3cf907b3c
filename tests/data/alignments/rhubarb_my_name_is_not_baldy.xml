<?xml version="1.0" encoding="utf-8"?>
<rhubarbResult>
  <metadata>
    <soundFile>C:\Users\anim\baldy.wav</soundFile>
    <duration>1.86</duration>
  </metadata>
  <mouthCues>
    <mouthCue start="0.00" end="0.22">X</mouthCue>
    <mouthCue start="0.22" end="0.31">A</mouthCue>
    <mouthCue start="0.31" end="0.45">D</mouthCue>
    <mouthCue start="0.45" end="0.52">B</mouthCue>
    <mouthCue start="0.52" end="0.66">C</mouthCue>
    <mouthCue start="0.66" end="0.74">A</mouthCue>
    <mouthCue start="0.74" end="0.88">B</mouthCue>
    <mouthCue start="0.88" end="0.95">X</mouthCue>
    <mouthCue start="0.95" end="1.01">B</mouthCue>
    <mouthCue start="1.01" end="1.14">D</mouthCue>
    <mouthCue start="1.14" end="1.21">B</mouthCue>
    <mouthCue start="1.21" end="1.28">A</mouthCue>
    <mouthCue start="1.28" end="1.40">E</mouthCue>
    <mouthCue start="1.40" end="1.47">H</mouthCue>
    <mouthCue start="1.47" end="1.66">B</mouthCue>
    <mouthCue start="1.66" end="1.86">X</mouthCue>
  </mouthCues>
</rhubarbResult>
