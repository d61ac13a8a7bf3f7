MODULE PickcellEGM
    ! pickcell's EGM joint streaming for YuMi's right arm (task T_ROB_R).
    ! Needs the EGM option and a UDPUC transmission protocol "PickcellEGM_R" (System Parameters,
    ! Communication > Transmission Protocol) pointing at the pickcell host, port 6511.
    ! The arm follows the joint targets pickcell streams; with no trajectory it holds its pose.
    ! Not tested on hardware by the pickcell project (no YuMi available): review before use.
    VAR egmident egm_id;
    VAR egmstate egm_state;
    CONST egm_minmax joint_conv := [-0.1, 0.1];

    PROC main()
        EGMReset egm_id;
        EGMGetId egm_id;
        EGMSetupUC ROB_R, egm_id, "default", "PickcellEGM_R" \Joint \CommTimeout:=1;
        WHILE TRUE DO
            EGMActJoint egm_id \J1:=joint_conv \J2:=joint_conv \J3:=joint_conv \J4:=joint_conv
                \J5:=joint_conv \J6:=joint_conv \J7:=joint_conv \MaxSpeedDeviation:=100;
            EGMRunJoint egm_id, EGM_STOP_HOLD \J1 \J2 \J3 \J4 \J5 \J6 \J7 \CondTime:=1e6 \RampInTime:=0.05;
        ENDWHILE
    ERROR
        IF ERRNO = ERR_UDPUC_COMM THEN
            ! pickcell stopped streaming: wait for it and start again.
            WaitTime 0.5;
            RETRY;
        ENDIF
    ENDPROC
ENDMODULE
