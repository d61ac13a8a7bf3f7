MODULE PickcellGripper
    ! pickcell's SmartGripper service (a background task, e.g. T_GRIP_R, Multitasking option).
    ! pickcell writes pc_grip_arg_mm, pc_grip_force_n and pc_grip_cmd over RWS, then bumps
    ! pc_grip_seq; this loop runs the command and answers with the width, the holding flag and
    ! pc_grip_done := pc_grip_seq. Commands: 1 = move to pc_grip_arg_mm, 2 = grip inwards.
    ! Not tested on hardware by the pickcell project (no YuMi available): review before use.
    PERS num pc_grip_cmd := 0;
    PERS num pc_grip_arg_mm := 0;
    PERS num pc_grip_force_n := 0;
    PERS num pc_grip_seq := 0;
    PERS num pc_grip_done := 0;
    PERS num pc_grip_width_mm := 0;
    PERS num pc_grip_holding := 0;

    PROC main()
        g_Init \Calibrate;
        WHILE TRUE DO
            IF pc_grip_seq <> pc_grip_done THEN
                IF pc_grip_cmd = 1 THEN
                    g_MoveTo pc_grip_arg_mm;
                ELSEIF pc_grip_cmd = 2 THEN
                    g_GripIn \holdForce:=pc_grip_force_n;
                ENDIF
                pc_grip_width_mm := g_GetPos();
                ! Stopped before the fingers met: something is between them.
                pc_grip_holding := 0;
                IF pc_grip_cmd = 2 AND pc_grip_width_mm > 1 THEN
                    pc_grip_holding := 1;
                ENDIF
                pc_grip_done := pc_grip_seq;
            ENDIF
            pc_grip_width_mm := g_GetPos();
            WaitTime 0.01;
        ENDWHILE
    ENDPROC
ENDMODULE
