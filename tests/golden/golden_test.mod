MODULE nocode_golden_test
    ! nocode-hrc program "golden test" version 2, generated 2026-01-01T00:00:00+00:00
    ! positions in the robot base frame (wobj0): mm; orientations as quaternions
    CONST speeddata vNocode := [100, 30, 5000, 1000];
    CONST zonedata zNocode := [FALSE, 5, 7.5, 7.5, 0.75, 7.5, 0.75];
    PROC main()
        ConfL \Off;
        MoveL [[500,-300,150],[0,1,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], vNocode, fine, tool0\WObj:=wobj0;
        MoveL [[500,-300,100],[0,1,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], vNocode, fine, tool0\WObj:=wobj0;
        MoveL [[550,-300,100],[0,1,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], vNocode, zNocode, tool0\WObj:=wobj0;
        MoveL [[550,-250,100],[0,1,0,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], vNocode, fine, tool0\WObj:=wobj0;
    ENDPROC
ENDMODULE
