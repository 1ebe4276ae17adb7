// Runs lcm.spy.Spy in this JVM and, after a delay, double-clicks the rows of the given
// channels in its channel table (as a user would) so their decoded-message viewers open.
// Used only by tools/lcm/spy_shot.py for the headless screenshot in docs/spy.png.
//   java -cp lcm.jar:jchart2d.jar:cblcm_types.jar:. SpyShot DELAY_MS CH1,CH2 -- <Spy args>
import java.awt.Component;
import java.awt.Container;
import java.awt.Frame;
import java.awt.Rectangle;
import java.awt.Window;
import java.awt.event.MouseEvent;
import javax.swing.JTable;
import javax.swing.SwingUtilities;

public class SpyShot {
    static JTable findTable(Component c) {
        if (c instanceof JTable) return (JTable) c;
        if (c instanceof Container)
            for (Component k : ((Container) c).getComponents()) {
                JTable t = findTable(k);
                if (t != null) return t;
            }
        return null;
    }

    public static void main(String[] args) throws Exception {
        int delay = Integer.parseInt(args[0]);
        String[] chans = args[1].split(",");
        int sep = 2;
        while (sep < args.length && !args[sep].equals("--")) sep++;
        String[] spyArgs = java.util.Arrays.copyOfRange(args, Math.min(sep + 1, args.length), args.length);
        lcm.spy.Spy.main(spyArgs);
        // the channel table alone first, at a fixed place, so the rates can be captured before
        // any viewer opens (a 1 kHz decoded viewer slows lcm-spy enough to back up the hub)
        Thread.sleep(1500);
        SwingUtilities.invokeAndWait(() -> {
            for (Frame f : Frame.getFrames())
                if (f.isVisible() && findTable(f) != null) {
                    f.setBounds(0, 0, 900, 260);
                    f.validate();
                }
        });
        System.err.println("SpyShot: table ready");
        Thread.sleep(Math.max(0, delay - 1500));
        SwingUtilities.invokeAndWait(() -> {
            for (Frame f : Frame.getFrames()) {
                JTable t = findTable(f);
                if (t == null) continue;
                for (String ch : chans)
                    for (int r = 0; r < t.getRowCount(); r++) {
                        if (!ch.equals(String.valueOf(t.getValueAt(r, 0)))) continue;
                        t.setRowSelectionInterval(r, r);
                        Rectangle b = t.getCellRect(r, 0, true);
                        int x = b.x + 5, y = b.y + b.height / 2;
                        long now = System.currentTimeMillis();
                        for (int id : new int[] {MouseEvent.MOUSE_PRESSED, MouseEvent.MOUSE_RELEASED,
                                                 MouseEvent.MOUSE_CLICKED})
                            t.dispatchEvent(new MouseEvent(t, id, now, 0, x, y, 2, false, MouseEvent.BUTTON1));
                        System.err.println("SpyShot: opened " + ch);
                    }
            }
        });
        Thread.sleep(1500);
        // tile: channel list top-left, viewers beside/below it
        SwingUtilities.invokeAndWait(() -> {
            int[][] slots = {{0, 0, 760, 330}, {770, 0, 830, 1000}, {0, 340, 760, 660}};
            int i = 1;
            for (Frame f : Frame.getFrames()) {
                if (!f.isVisible()) continue;
                int[] s = findTable(f) != null ? slots[0] : slots[Math.min(i++, slots.length - 1)];
                f.setBounds(s[0], s[1], s[2], s[3]);
                f.validate();
            }
        });
        System.err.println("SpyShot: tiled");
    }
}
